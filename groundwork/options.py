"""Config fields that carry their documentation: :func:`option` is ``dataclasses.field`` with
the help text every config dataclass gives its fields (read by :mod:`groundwork.cliargs`
for the command lines, and by the docs)."""
from __future__ import annotations

import dataclasses
from typing import Any, Callable


def option(default: Any = dataclasses.MISSING, help: str = "", *,
           factory: Callable[[], Any] | None = None, choices: tuple[Any, ...] | None = None) -> Any:
    """A dataclass field with ``default`` (or ``factory`` for a mutable or nested default) and
    its ``help`` text in the field's metadata; ``choices``, the values it may take, become the
    command line's choices (the dataclass checks them itself)."""
    meta: dict[str, Any] = {"help": help}
    if choices is not None:
        meta["choices"] = tuple(choices)
    if factory is not None:
        if default is not dataclasses.MISSING:
            raise TypeError("option: give a default or a factory, not both")
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


class ConfigError(ValueError):
    """A config table that does not build its dataclass: every problem found, one a line, each
    naming where it is (the file and the table)."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__(problems[0] if len(problems) == 1 else
                         f"{len(problems)} problems:\n  " + "\n  ".join(problems))


def from_dict(cls: type, data: dict[str, Any], where: str,
              prepare: Callable[[type, dict[str, Any], str], dict[str, Any]] | None = None) -> Any:
    """An instance of the config dataclass ``cls`` from a dict of its fields (a TOML table, a
    JSON card's entry): nested dataclasses from nested tables, tuples from lists, ints taken as
    floats. Raises :class:`ConfigError` listing every unknown key and every value of the wrong
    type, each naming ``where`` and the key. ``prepare(cls, data, where)``, if given, rewrites a
    table before it is read (older key names, say)."""
    problems: list[str] = []
    value = _from_dict(cls, data, where, prepare, problems)
    if problems:
        raise ConfigError(problems)
    return value


def _from_dict(cls, data, where, prepare, problems):
    import types
    import typing

    if prepare is not None:
        data = prepare(cls, data, where)
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        problems.append(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
    kw: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            continue
        typ = hints[key]
        if value is None and type(None) in typing.get_args(typ):   # an optional field left unset
            kw[key] = None
            continue
        if dataclasses.is_dataclass(typ):
            if not isinstance(value, dict):
                problems.append(f"{where}: [{key}] must be a table")
                continue
            kw[key] = _from_dict(typ, value, f"{where} [{key}]", prepare, problems)
        elif typing.get_origin(typ) is tuple:
            if not isinstance(value, (list, tuple)):
                problems.append(f"{where}: {key} must be a list, got {value!r}")
                continue
            kw[key] = tuple(tuple(v) if isinstance(v, list) else v for v in value)   # pairs come back as lists
        elif typ is float and isinstance(value, int) and not isinstance(value, bool):
            kw[key] = float(value)
        else:
            base = typing.get_args(typ)[0] if typing.get_origin(typ) in (typing.Union, types.UnionType) else typ
            if isinstance(base, type) and not isinstance(value, base):
                problems.append(f"{where}: {key} must be {base.__name__}, got {value!r}")
                continue
            kw[key] = value
    if problems:
        return None
    return cls(**kw)
