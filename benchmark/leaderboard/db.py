"""The leaderboard's SQLite database: its schema (rows are inserted once; triggers refuse updates
and deletes), connections, and reading rows back.
"""
from __future__ import annotations

import json
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

from benchmark.protocol import PROTOCOL_VERSION
from benchmark.splits import DATASET_VERSION, SPLIT_VERSION
from groundwork.version import __version__

SCHEMA = """
CREATE TABLE IF NOT EXISTS results (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    name TEXT NOT NULL,
    track TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    is_baseline INTEGER NOT NULL DEFAULT 0,
    kind TEXT NOT NULL,
    submitted_at TEXT NOT NULL,
    episodes INTEGER NOT NULL,
    solved_ratio REAL, mean_steps REAL, mean_distance REAL, auc_30 REAL, final_coverage_30 REAL,
    chamfer REAL, chamfer_m REAL,
    curve TEXT NOT NULL,
    eval_wall_s REAL,
    package_version TEXT NOT NULL, protocol_version TEXT NOT NULL, split_version TEXT NOT NULL,
    dataset_hash TEXT NOT NULL,
    UNIQUE (sha256, track, episodes, protocol_version)
);
CREATE TRIGGER IF NOT EXISTS results_no_update BEFORE UPDATE ON results
BEGIN SELECT RAISE(ABORT, 'leaderboard rows are never overwritten'); END;
CREATE TRIGGER IF NOT EXISTS results_no_delete BEFORE DELETE ON results
BEGIN SELECT RAISE(ABORT, 'leaderboard rows are never deleted'); END;
"""


METRICS = ("solved_ratio", "mean_steps", "mean_distance", "auc_30", "final_coverage_30", "chamfer", "chamfer_m")
#: Protocol 2's metrics (means; ``stats`` holds their IQMs, intervals and per-geometry units).
METRICS_V2 = ("view_efficiency", "normalized_auc_30", "coverage_5", "coverage_10")
#: What a submission may declare of its training: env steps, wall seconds, hardware (text).
DECLARED = {"env_steps": "INTEGER", "train_wall_s": "REAL", "hardware": "TEXT"}
#: What a row was scored through: the policy's sensor (scanrl.sensors; NULL for a baseline, which
#: sees no frames, and for rows from before it was recorded, all of them gray).
SCORED_WITH = {"sensor": "TEXT"}
#: Columns added to the results table since it was first made: a database of before gains them
#: (its rows keep NULL there: a protocol-1 row has no ceiling metrics, nor declared budgets).
ADDED_COLUMNS = {**{m: "REAL" for m in METRICS_V2}, "stats": "TEXT", **DECLARED, **SCORED_WITH}


class LeaderboardError(ValueError):
    """A submission the leaderboard refuses (duplicate, failed evaluation, bad track)."""


def connect(db: str | Path) -> sqlite3.Connection:
    db = Path(db)
    db.parent.mkdir(parents=True, exist_ok=True)
    con = sqlite3.connect(str(db), timeout=30, isolation_level=None)
    con.row_factory = sqlite3.Row
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA foreign_keys=ON")
    con.executescript(SCHEMA)
    have = {r[1] for r in con.execute("PRAGMA table_info(results)")}
    for name, kind in ADDED_COLUMNS.items():
        if name not in have:
            con.execute(f"ALTER TABLE results ADD COLUMN {name} {kind}")
    return con


def existing(con: sqlite3.Connection, sha256: str, track: str) -> sqlite3.Row | None:
    """The row of this file on ``track`` under the current protocol, or None (a file scored under
    an earlier protocol may be scored again)."""
    return con.execute("SELECT * FROM results WHERE sha256 = ? AND track = ? AND protocol_version = ? "
                       "ORDER BY id LIMIT 1", (sha256, track, PROTOCOL_VERSION)).fetchone()


def insert_values(name: str, track: str, sha: str, kind: str, doc: dict, baseline: bool,
                  declared: dict | None = None) -> tuple[str, tuple]:
    """(column list, values) of a result row for ``doc`` (a scoring result); ``declared``: the
    training budget the submission states (keys of :data:`DECLARED`; absent ones stay NULL)."""
    s = doc["summary"]
    row = {"name": name, "track": track, "sha256": sha, "is_baseline": int(baseline), "kind": kind,
           "submitted_at": datetime.now(timezone.utc).isoformat(timespec="seconds"), "episodes": s["episodes"],
           **{m: s[m] for m in METRICS}, **{m: s.get(m) for m in METRICS_V2},
           "stats": json.dumps(doc["stats"]) if doc.get("stats") is not None else None,
           **{k: (declared or {}).get(k) for k in DECLARED}, "sensor": doc.get("sensor"),
           "curve": json.dumps(doc["curve"]), "eval_wall_s": doc["eval_wall_s"],
           "package_version": __version__, "protocol_version": PROTOCOL_VERSION, "split_version": SPLIT_VERSION,
           "dataset_hash": DATASET_VERSION["dataset_hash"]}
    return ", ".join(row), tuple(row.values())


def insert_row(con, name: str, track: str, sha: str, kind: str, doc: dict, baseline: bool,
               declared: dict | None = None) -> int:
    cols, values = insert_values(name, track, sha, kind, doc, baseline, declared)
    with con:   # one transaction: the row is there whole or not at all
        con.execute("BEGIN IMMEDIATE")
        cur = con.execute(f"INSERT INTO results ({cols}) VALUES ({', '.join('?' * len(values))})", values)
    return int(cur.lastrowid)


def rows(db: str | Path, track: str | None = None) -> list[dict]:
    """Every row (of ``track``), ``stats`` parsed (None for a protocol-1 row)."""
    con = connect(db)
    try:
        q = "SELECT * FROM results" + (" WHERE track = ?" if track else "") + " ORDER BY track, auc_30 DESC, id"
        out = [dict(r) for r in con.execute(q, (track,) if track else ())]
    finally:
        con.close()
    for r in out:
        r["stats"] = json.loads(r["stats"]) if r.get("stats") else None
    return out
