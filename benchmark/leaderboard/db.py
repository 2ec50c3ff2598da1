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
from benchmark.tracks import TRACKS
from houses3k.core.version import __version__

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
    return con


def existing(con: sqlite3.Connection, sha256: str, track: str) -> sqlite3.Row | None:
    return con.execute("SELECT * FROM results WHERE sha256 = ? AND track = ? ORDER BY id LIMIT 1",
                       (sha256, track)).fetchone()


def insert_values(name: str, track: str, sha: str, kind: str, doc: dict, baseline: bool) -> tuple[str, tuple]:
    """(column list, values) of a result row for ``doc`` (a scoring result)."""
    s = doc["summary"]
    row = {"name": name, "track": track, "sha256": sha, "is_baseline": int(baseline), "kind": kind,
           "submitted_at": datetime.now(timezone.utc).isoformat(timespec="seconds"), "episodes": s["episodes"],
           **{m: s[m] for m in METRICS}, "curve": json.dumps(doc["curve"]), "eval_wall_s": doc["eval_wall_s"],
           "package_version": __version__, "protocol_version": PROTOCOL_VERSION, "split_version": SPLIT_VERSION,
           "dataset_hash": DATASET_VERSION["dataset_hash"]}
    return ", ".join(row), tuple(row.values())


def insert_row(con, name: str, track: str, sha: str, kind: str, doc: dict, baseline: bool) -> int:
    cols, values = insert_values(name, track, sha, kind, doc, baseline)
    with con:   # one transaction: the row is there whole or not at all
        con.execute("BEGIN IMMEDIATE")
        cur = con.execute(f"INSERT INTO results ({cols}) VALUES ({', '.join('?' * len(values))})", values)
    return int(cur.lastrowid)


def rows(db: str | Path, track: str | None = None) -> list[dict]:
    con = connect(db)
    try:
        q = "SELECT * FROM results" + (" WHERE track = ?" if track else "") + " ORDER BY track, auc_30 DESC, id"
        return [dict(r) for r in con.execute(q, (track,) if track else ())]
    finally:
        con.close()


def table_text(db: str | Path, track: str | None = None) -> str:
    out = []
    for tr in ([track] if track else TRACKS):
        rs = rows(db, tr)
        if not rs:
            continue
        out.append(f"== {tr} ==")
        out.append(f"{'#':>3} {'name':24s} {'kind':4s} {'eps':>4} {'solved':>7} {'steps':>6} {'AUC30':>6} "
                   f"{'cov30':>6} {'chamfer':>8} {'submitted':>20}")
        for r in rs:
            tag = "base" if r["is_baseline"] else "sub"
            out.append(f"{r['id']:>3} {r['name'][:24]:24s} {tag:4s} {r['episodes']:>4} {100 * r['solved_ratio']:6.1f}% "
                       f"{r['mean_steps']:6.1f} {100 * r['auc_30']:5.1f}% {100 * r['final_coverage_30']:5.1f}% "
                       f"{r['chamfer']:8.2f} {r['submitted_at']:>20}")
    return "\n".join(out) if out else "(no rows yet)"
