"""The leaderboard: submitted ONNX policies scored on a track, one SQLite row each.

``submit`` validates the file (:mod:`benchmark.submission`), refuses a file already scored on
the track (same sha256), scores it in a separate process under a wall-time and memory limit
(:mod:`benchmark.worker`), and only then inserts its row, in one transaction: a crash or a limit
hit mid-evaluation leaves no row. Rows are never changed or deleted (triggers refuse it); the
database runs in WAL mode. Baselines are rows too (``is_baseline``), so a submission is always
shown against them.
"""
from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Limits:
    """Resources of one evaluation: wall seconds and address-space bytes of the worker."""

    wall_s: float = 3600.0
    memory_bytes: int = 16 * 2**30
    max_houses: int = 0   # 0 = the whole track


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


def _limit_memory(nbytes: int):
    def apply():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))
    return apply


def score_in_worker(player: str, track: str, kind: str, limits: Limits, workers: int = 0) -> dict:
    """Run :mod:`benchmark.worker` in a child process under ``limits``; its summary dict."""
    with tempfile.TemporaryDirectory(prefix="lb-") as tmp:
        out = Path(tmp) / "result.json"
        cmd = [sys.executable, "-m", "benchmark.worker", "--player", player, "--track", track, "--kind", kind,
               "--max-houses", str(limits.max_houses), "--workers", str(workers), "--out", str(out)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=limits.wall_s,
                                  preexec_fn=_limit_memory(limits.memory_bytes) if limits.memory_bytes else None,
                                  env={**os.environ, "PYTHONHASHSEED": "0"})
        except subprocess.TimeoutExpired:
            raise LeaderboardError(f"evaluation of {player} on {track} passed the {limits.wall_s:.0f} s limit: "
                                   "no row written") from None
        if proc.returncode != 0 or not out.exists():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            raise LeaderboardError(f"evaluation of {player} on {track} failed (exit {proc.returncode}): "
                                   + " | ".join(tail) + "; no row written")
        doc = json.loads(out.read_text())
        doc["eval_wall_s"] = time.perf_counter() - t0
        return doc


def _insert(con, name: str, track: str, sha: str, kind: str, doc: dict, baseline: bool) -> int:
    s = doc["summary"]
    row = {"name": name, "track": track, "sha256": sha, "is_baseline": int(baseline), "kind": kind,
           "submitted_at": datetime.now(timezone.utc).isoformat(timespec="seconds"), "episodes": s["episodes"],
           **{m: s[m] for m in METRICS}, "curve": json.dumps(doc["curve"]), "eval_wall_s": doc["eval_wall_s"],
           "package_version": __version__, "protocol_version": PROTOCOL_VERSION, "split_version": SPLIT_VERSION,
           "dataset_hash": DATASET_VERSION["dataset_hash"]}
    cols = ", ".join(row)
    with con:   # one transaction: the row is there whole or not at all
        con.execute("BEGIN IMMEDIATE")
        cur = con.execute(f"INSERT INTO results ({cols}) VALUES ({', '.join('?' * len(row))})", tuple(row.values()))
    return int(cur.lastrowid)


def submit(db: str | Path, onnx_file: str | Path, name: str, track: str, limits: Limits = Limits(),
           workers: int = 0) -> int:
    """Validate, score and record a submission; returns its row id."""
    from benchmark.submission import validate

    if track not in TRACKS:
        raise LeaderboardError(f"unknown track {track!r} (known: {', '.join(TRACKS)})")
    if not name or len(name) > 80:
        raise LeaderboardError("a submission needs a name of 1-80 characters")
    sub = validate(onnx_file)
    con = connect(db)
    try:
        dup = existing(con, sub.sha256, track)
        if dup is not None:
            raise LeaderboardError(f"{onnx_file} is already on the {track} track as row {dup['id']} "
                                   f"({dup['name']!r}, {dup['submitted_at']}): identical file (sha256 {sub.sha256[:12]})")
        if track == "hidden":
            from benchmark.tracks import hidden_seed

            hidden_seed()   # fail before the evaluation, not inside it
        doc = score_in_worker(str(Path(onnx_file).resolve()), track, sub.kind, limits, workers)
        return _insert(con, name, track, sub.sha256, sub.kind, doc, baseline=False)
    finally:
        con.close()


def add_baselines(db: str | Path, track: str, players=("circ27", "random", "infogain", "oracle"),
                  limits: Limits = Limits(), workers: int = 0) -> list[int]:
    """Score the non-learned baselines on ``track`` and record them (once each)."""
    ids = []
    con = connect(db)
    try:
        for p in players:
            sha = f"baseline:{p}"
            row = existing(con, sha, track)
            if row is not None:
                ids.append(int(row["id"]))
                continue
            doc = score_in_worker(p, track, "discrete", limits, workers)
            ids.append(_insert(con, p, track, sha, "discrete", doc, baseline=True))
    finally:
        con.close()
    return ids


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
