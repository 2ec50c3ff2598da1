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
            parser.add_argument(flag, dest=f.name, type=conv, default=default,
                                help=f"{help_} (default: {default})")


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
