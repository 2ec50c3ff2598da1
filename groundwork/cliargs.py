"""Command lines generated from typed config dataclasses: one flag per field, the field's
``help`` metadata as its documentation, the dataclass default as the flag's default."""
from __future__ import annotations

import argparse
import dataclasses
import typing
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


def add_dataclass_args(parser: argparse.ArgumentParser, cls: type, skip: tuple[str, ...] = ()) -> None:
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        flag = "--" + f.name.replace("_", "-")
        typ = hints[f.name]
        help_ = f.metadata.get("help", "")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        if typ is bool:
            parser.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=default,
                                help=help_)
        elif typing.get_origin(typ) is tuple:
            item = typing.get_args(typ)[0]
            parser.add_argument(flag, dest=f.name, type=item, nargs="+", default=default,
                                help=f"{help_} (default: {' '.join(map(str, default))})")
        elif not isinstance(typ, type) or typ not in (int, float, str, Path):
            continue   # nested configs and optional values are not flags
        else:
            conv = Path if typ is Path else typ
            # a help text that says its default itself (an empty string's meaning) keeps its own words
            shown = help_ if "(default" in help_ or default == "" else f"{help_} (default: {default})"
            parser.add_argument(flag, dest=f.name, type=conv, default=default, help=shown,
                                choices=f.metadata.get("choices"))


def dataclass_from_args(cls: type[T], ns: argparse.Namespace, **extra: Any) -> T:
    kw = {f.name: (tuple(v) if isinstance(v, list) else v)
          for f in dataclasses.fields(cls) if hasattr(ns, f.name) for v in [getattr(ns, f.name)]}
    kw.update(extra)
    return cls(**kw)


def add_execution_args(parser: argparse.ArgumentParser, *, workers_help: str = "processes",
                       workers_default: int = 0, executor: bool = False, data_dir: bool = False) -> None:
    """The flags every long job shares: ``--workers`` (0 = all cores), and where asked
    ``--executor local|ray`` with ``--ray-address``, and ``--data-dir``."""
    parser.add_argument("--workers", type=int, default=workers_default,
                        help=f"{workers_help} (0 = all cores; default: {workers_default})")
    if executor:
        parser.add_argument("--executor", choices=("local", "ray"), default="local",
                            help="local processes or a Ray cluster (default: local)")
        parser.add_argument("--ray-address", default="",
                            help="Ray cluster address (default: a local Ray instance)")
    if data_dir:
        parser.add_argument("--data-dir", default=None,
                            help="a generated dataset (default: build houses in memory)")


def _shows_default(action: argparse.Action) -> bool:
    """Whether an option has a default worth printing: not a flag, not required, not None."""
    unset = action.default is None or action.default is argparse.SUPPRESS or isinstance(action.default, bool)
    return bool(action.option_strings) and not unset and not action.required


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Every option's help ends with its default, unless it says it already or has none to say
    (a flag, a required option, one whose default is None)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = (action.help or "").strip()
        if _shows_default(action) and "default" not in text and "%(default)" not in text:
            value = " ".join(map(str, action.default)) if isinstance(action.default, (list, tuple)) else action.default
            text = f"{text} (default: {value})" if text else f"default: {value}"
        return text


class CommandParser(argparse.ArgumentParser):
    """The parser of a command and its subcommands: help texts with their defaults
    (:class:`DefaultsHelpFormatter`), for every subcommand too."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def _add_action(self, action: argparse.Action) -> argparse.Action:
        # an option given no help still shows its default (argparse prints no line for help=None)
        if action.help is None and _shows_default(action):
            action.help = "default: %(default)s"
        return super()._add_action(action)
