"""The leaderboard service's state in its SQLite database, beside the result rows: API tokens
(only their sha256 is kept) and submissions as a job queue.

A submission is committed as ``queued`` before the upload is answered. Job runners
(:mod:`benchmark.leaderboard.runner`) claim jobs one at a time under a lease (``lease_until``),
which they renew while their evaluation process (:mod:`benchmark.leaderboard.worker`) scores the
file; a job whose lease ran out (its runner died) is claimed again, at most ``MAX_TRIES`` times in
all, then ``failed``. A job's result row and its ``scored`` status are written in one
transaction, by the runner that holds the lease: a row lands once, whatever crashes. The
``worker`` argument of :func:`claim`, :func:`renew` and :func:`finish` (and the table's column of
that name) is the claiming runner's name.

Statuses: ``queued``, ``running``, ``scored``, ``refused`` (the file broke a rule or a limit),
``failed`` (the service could not score it).
"""
from __future__ import annotations

import errno
import hashlib
import secrets
import sqlite3
import time
from pathlib import Path

from benchmark.leaderboard.db import DECLARED, connect, insert_values
from benchmark.protocol import PROTOCOL_VERSION

SCHEMA = """
CREATE TABLE IF NOT EXISTS tokens (
    name TEXT PRIMARY KEY,
    token_sha256 TEXT NOT NULL UNIQUE,
    created_at REAL NOT NULL,
    revoked_at REAL
);
CREATE TABLE IF NOT EXISTS submissions (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    name TEXT NOT NULL,
    track TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    token_name TEXT NOT NULL,
    path TEXT NOT NULL,
    status TEXT NOT NULL DEFAULT 'queued',
    reason TEXT,
    row_id INTEGER,
    tries INTEGER NOT NULL DEFAULT 0,
    worker TEXT,
    lease_until REAL,
    houses_done INTEGER,
    houses_total INTEGER,
    created_at REAL NOT NULL,
    updated_at REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS submissions_status ON submissions (status, id);
"""

STATUSES = ("queued", "running", "scored", "refused", "failed")
MAX_TRIES = 3


#: Columns added to the submissions table since it was first made: a database of before gains them.
ADDED_COLUMNS = {"houses_done": "INTEGER", "houses_total": "INTEGER", **DECLARED, "sensor": "TEXT"}


def open_db(db: str | Path) -> sqlite3.Connection:
    """A connection to the leaderboard database with the service's tables."""
    con = connect(db)
    con.executescript(SCHEMA)
    have = {r[1] for r in con.execute("PRAGMA table_info(submissions)")}
    for name, kind in ADDED_COLUMNS.items():
        if name not in have:
            con.execute(f"ALTER TABLE submissions ADD COLUMN {name} {kind}")
    con.commit()
    return con


def set_progress(con: sqlite3.Connection, job_id: int, worker: str, done: int, total: int) -> None:
    """Houses scored of the job's total, as its runner (``worker``, the lease holder) last saw."""
    with con:
        con.execute("UPDATE submissions SET houses_done = ?, houses_total = ? WHERE id = ? AND worker = ?",
                    (int(done), int(total), job_id, worker))


def out_of_space(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk (or the database's quota) is full: SQLite's SQLITE_FULL, or
    ENOSPC / EDQUOT from the file system."""
    if isinstance(exc, sqlite3.OperationalError):
        return "full" in str(exc).lower()
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)


def token_digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def add_token(con: sqlite3.Connection, name: str) -> str:
    """A new token for ``name`` (returned once; only its digest is stored)."""
    if not name or len(name) > 80 or not name.isprintable():
        raise ValueError("a token name needs 1-80 printable characters")
    token = secrets.token_urlsafe(32)
    try:
        with con:
            con.execute("INSERT INTO tokens (name, token_sha256, created_at) VALUES (?, ?, ?)",
                        (name, token_digest(token), time.time()))
    except sqlite3.IntegrityError:
        raise ValueError(f"a token named {name!r} exists already (revoke it first)") from None
    return token


def revoke_token(con: sqlite3.Connection, name: str) -> None:
    with con:
        cur = con.execute("DELETE FROM tokens WHERE name = ?", (name,))
    if cur.rowcount == 0:
        raise ValueError(f"no token named {name!r}")


def list_tokens(con: sqlite3.Connection) -> list[dict]:
    return [dict(r) for r in con.execute("SELECT name, created_at FROM tokens ORDER BY name")]


def token_owner(con: sqlite3.Connection, token: str) -> str | None:
    """The name of a valid token, or None."""
    r = con.execute("SELECT name FROM tokens WHERE token_sha256 = ?", (token_digest(token),)).fetchone()
    return None if r is None else r["name"]


def recent_submissions(con: sqlite3.Connection, token_name: str, seconds: float = 86400.0) -> int:
    return con.execute("SELECT COUNT(*) FROM submissions WHERE token_name = ? AND created_at > ?",
                       (token_name, time.time() - seconds)).fetchone()[0]


def submit_again_in(con: sqlite3.Connection, token_name: str, limit: int, seconds: float = 86400.0) -> float:
    """Seconds until ``token_name`` has fewer than ``limit`` submissions in the last ``seconds``
    (0 if it has already)."""
    r = con.execute("SELECT created_at FROM submissions WHERE token_name = ? AND created_at > ? "
                    "ORDER BY created_at DESC LIMIT 1 OFFSET ?",
                    (token_name, time.time() - seconds, max(limit - 1, 0))).fetchone()
    return 0.0 if r is None else max(r["created_at"] + seconds - time.time(), 0.0)


def duplicate(con: sqlite3.Connection, sha256: str, track: str) -> str | None:
    """Why a file with ``sha256`` cannot be submitted to ``track`` again, or None."""
    r = con.execute("SELECT id, name FROM results WHERE sha256 = ? AND track = ? AND protocol_version = ? LIMIT 1",
                    (sha256, track, PROTOCOL_VERSION)).fetchone()
    if r is not None:
        return f"this file is already on the {track} track as row {r['id']} ({r['name']!r})"
    r = con.execute("SELECT id, status FROM submissions WHERE sha256 = ? AND track = ? AND status IN "
                    "('queued', 'running', 'scored') LIMIT 1", (sha256, track)).fetchone()
    if r is not None:
        return f"this file was already submitted to the {track} track (submission {r['id']}, {r['status']})"
    return None


def enqueue(con: sqlite3.Connection, name: str, track: str, sha256: str, token_name: str, path: str,
            declared: dict | None = None) -> int:
    """Queue a submission (``declared``: the training budget it states, keys of
    :data:`~benchmark.leaderboard.db.DECLARED`, and the ``sensor`` it sees through, if it names one);
    committed when this returns."""
    now = time.time()
    d = declared or {}
    with con:
        con.execute("BEGIN IMMEDIATE")
        cur = con.execute("INSERT INTO submissions (name, track, sha256, token_name, path, created_at, updated_at, "
                          "env_steps, train_wall_s, hardware, sensor) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                          (name, track, sha256, token_name, path, now, now, d.get("env_steps"),
                           d.get("train_wall_s"), d.get("hardware"), d.get("sensor")))
    return int(cur.lastrowid)


def get(con: sqlite3.Connection, job_id: int) -> dict | None:
    r = con.execute("SELECT * FROM submissions WHERE id = ?", (job_id,)).fetchone()
    return None if r is None else dict(r)


def counts(con: sqlite3.Connection) -> dict[str, int]:
    got = dict(con.execute("SELECT status, COUNT(*) FROM submissions GROUP BY status").fetchall())
    return {s: int(got.get(s, 0)) for s in STATUSES}


def claim(con: sqlite3.Connection, worker: str, lease_s: float) -> dict | None:
    """Atomically take the oldest queued job, or one whose lease ran out; None if there is none.
    A job that has used its ``MAX_TRIES`` is marked ``failed`` instead."""
    now = time.time()
    with con:
        con.execute("BEGIN IMMEDIATE")
        for r in con.execute("SELECT id, tries FROM submissions WHERE status = 'running' AND lease_until < ? "
                             "AND tries >= ?", (now, MAX_TRIES)).fetchall():
            con.execute("UPDATE submissions SET status = 'failed', reason = ?, worker = NULL, updated_at = ? "
                        "WHERE id = ?", (f"its worker stopped {r['tries']} times while scoring it", now, r["id"]))
        r = con.execute("SELECT id FROM submissions WHERE status = 'queued' "
                        "OR (status = 'running' AND lease_until < ?) ORDER BY id LIMIT 1", (now,)).fetchone()
        if r is None:
            return None
        con.execute("UPDATE submissions SET status = 'running', worker = ?, lease_until = ?, tries = tries + 1, "
                    "updated_at = ? WHERE id = ?", (worker, now + lease_s, now, r["id"]))
        return dict(con.execute("SELECT * FROM submissions WHERE id = ?", (r["id"],)).fetchone())


def renew(con: sqlite3.Connection, job_id: int, worker: str, lease_s: float) -> bool:
    """Extend the lease; False if the job is no longer this worker's."""
    with con:
        cur = con.execute("UPDATE submissions SET lease_until = ? WHERE id = ? AND worker = ? AND status = 'running'",
                          (time.time() + lease_s, job_id, worker))
    return cur.rowcount == 1


def finish(con: sqlite3.Connection, job_id: int, worker: str, status: str, reason: str | None = None,
           result: dict | None = None) -> bool:
    """End a job this worker holds: ``refused``/``failed`` with a reason, or ``scored`` with its
    result row (``result``: :func:`benchmark.leaderboard.db.insert_values`'s arguments), row and
    status in one transaction. False (and nothing written) if the lease was lost."""
    now = time.time()
    with con:
        con.execute("BEGIN IMMEDIATE")
        mine = con.execute("SELECT 1 FROM submissions WHERE id = ? AND worker = ? AND status = 'running'",
                           (job_id, worker)).fetchone()
        if mine is None:
            return False
        row_id = None
        if result is not None:
            cols, values = insert_values(**result)
            cur = con.execute(f"INSERT INTO results ({cols}) VALUES ({', '.join('?' * len(values))})", values)
            row_id = int(cur.lastrowid)
        con.execute("UPDATE submissions SET status = ?, reason = ?, row_id = ?, worker = NULL, lease_until = NULL, "
                    "updated_at = ? WHERE id = ?", (status, reason, row_id, now, job_id))
    return True
