"""``benchmark db backup`` and ``benchmark db restore``: a consistent copy of the leaderboard's
database taken while the service runs, and the way back.

The copy is SQLite's online backup (``sqlite3.Connection.backup``), a few pages at a time, so that
runners and the server go on writing meanwhile: SQLite restarts the copy when the database changes
under it, and the result is the database as of one moment, never a torn file (a plain ``cp`` of
a database in WAL mode can be). It is written beside its destination and renamed into place once
``PRAGMA integrity_check`` passes. The uploaded files are not in it: they are named by their
digest under ``submissions/`` and can be copied with any tool.
"""
from __future__ import annotations

import os
import sqlite3
import tempfile
from pathlib import Path

from groundwork.problems import PathProblem

#: the tables a leaderboard database has (benchmark.leaderboard.db and .jobs)
TABLES = ("results", "submissions", "tokens")


class BackupError(PathProblem):
    """A database that cannot be backed up or restored: the path and the problem."""


def _check(con: sqlite3.Connection, path: Path) -> dict[str, int]:
    """The row counts of a leaderboard database; a BackupError if it is damaged or not one."""
    try:
        ok = con.execute("PRAGMA integrity_check").fetchone()[0]
        have = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.DatabaseError as exc:
        raise BackupError(path, f"not an SQLite database ({exc})") from None
    if ok != "ok":
        raise BackupError(path, f"fails SQLite's integrity check: {ok}")
    missing = [t for t in TABLES if t not in have]
    if missing:
        raise BackupError(path, f"not a leaderboard database (no table {', '.join(missing)})")
    return {t: con.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in TABLES}


def _copy(src: sqlite3.Connection, dst_path: Path, pages: int) -> dict[str, int]:
    """``src`` copied to ``dst_path`` through a checked temporary file; the copy's row counts."""
    dst_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dst_path.name}.", suffix=".tmp", dir=dst_path.parent)
    os.close(fd)
    try:
        dst = sqlite3.connect(tmp)
        try:
            src.backup(dst, pages=pages)
            counts = _check(dst, dst_path)
        finally:
            dst.close()
        os.replace(tmp, dst_path)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return counts


def backup(db: str | Path, out: str | Path, pages: int = 64) -> dict[str, int]:
    """A consistent copy of the database ``db`` at ``out`` (replaced if there), taken while others
    write to ``db``; the copy's row counts by table."""
    db, out = Path(db), Path(out)
    if not db.is_file():
        raise BackupError(db, "no such database")
    if out.resolve() == db.resolve():
        raise BackupError(out, "a backup cannot be written over the database it copies")
    src = sqlite3.connect(db, timeout=30)   # read only in effect; mode=ro cannot open a WAL database no one has open
    try:
        _check(src, db)
        return _copy(src, out, pages)
    finally:
        src.close()


def restore(backup_path: str | Path, db: str | Path, force: bool = False) -> dict[str, int]:
    """The backup at ``backup_path`` made the database at ``db``, checked first; an existing
    ``db`` is replaced only with ``force`` (stop the service first: its write-ahead log is
    dropped with it). The restored database's row counts by table."""
    backup_path, db = Path(backup_path), Path(db)
    if not backup_path.is_file():
        raise BackupError(backup_path, "no such backup")
    if db.exists() and not force:
        raise BackupError(db, "a database is already there: pass --force to replace it (with the service stopped)")
    src = sqlite3.connect(f"file:{backup_path}?mode=ro", uri=True)
    try:
        _check(src, backup_path)
        for extra in ("-wal", "-shm"):   # the replaced database's log would be replayed onto the backup
            Path(f"{db}{extra}").unlink(missing_ok=True)
        return _copy(src, db, pages=-1)
    finally:
        src.close()
