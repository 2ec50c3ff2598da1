"""Atomic file writes: write to a temporary file beside the target, then rename over it.

A crash or Ctrl-C mid-write leaves at worst a ``.tmp`` file, never a half-written target;
:func:`remove_stale_temps` clears those on the next run.
"""
from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import os
from pathlib import Path
from typing import Iterator

TMP_MARK = ".tmp-"


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target`` (same suffix, for writers that look at it);
    on success it is renamed onto ``target``, on error removed."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.stem}{TMP_MARK}{os.getpid()}{target.suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def write_bytes(target: str | os.PathLike[str], data: bytes) -> None:
    with atomic_path(target) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def write_text(target: str | os.PathLike[str], text: str) -> None:
    write_bytes(target, text.encode("utf-8"))


def write_csv(
    target: str | os.PathLike[str], rows: list[dict], fields: tuple[str, ...] | list[str] | None = None
) -> None:
    """Write ``rows`` (dicts) as CSV with a header, atomically; ``fields`` default to the first row's keys."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, list(fields) if fields is not None else list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_text(target, buf.getvalue())


def remove_stale_temps(directory: str | os.PathLike[str]) -> int:
    """Delete leftovers of interrupted writes in ``directory``; returns how many."""
    n = 0
    d = Path(directory)
    if d.is_dir():
        for p in d.iterdir():
            if TMP_MARK in p.name:
                p.unlink(missing_ok=True)
                n += 1
    return n


def sha256_file(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
