"""Config fields that carry their documentation: :func:`option` is ``dataclasses.field`` with
the help text every config dataclass gives its fields (read by :mod:`houses3k.core.cliargs`
for the command lines, and by the docs)."""
from __future__ import annotations

import dataclasses
from typing import Any, Callable


def option(default: Any = dataclasses.MISSING, help: str = "", *,
           factory: Callable[[], Any] | None = None) -> Any:
    """A dataclass field with ``default`` (or ``factory`` for a mutable or nested default) and
    its ``help`` text in the field's metadata."""
    if factory is not None:
        if default is not dataclasses.MISSING:
            raise TypeError("option: give a default or a factory, not both")
        return dataclasses.field(default_factory=factory, metadata={"help": help})
    return dataclasses.field(default=default, metadata={"help": help})
