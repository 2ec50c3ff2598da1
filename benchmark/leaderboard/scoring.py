"""Scoring a submission: validate it, score it in a child process under a wall-time and an
address-space limit, and only then insert its row, in one transaction. Baselines are rows too.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from benchmark.leaderboard.db import LeaderboardError, connect, existing, insert_row
from benchmark.leaderboard.submission import validate
from benchmark.tracks import TRACKS, hidden_seed


@dataclass(frozen=True)
class Limits:
    """Resources of one evaluation: wall seconds and address-space bytes of the worker."""

    wall_s: float = 3600.0
    memory_bytes: int = 16 * 2**30
    max_houses: int = 0   # 0 = the whole track


def _limit_memory(nbytes: int):
    def apply():
        # resource: Unix only
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))
    return apply


def score_in_worker(player: str, track: str, kind: str, limits: Limits, workers: int = 0) -> dict:
    """Run :mod:`benchmark.leaderboard.worker` in a child process under ``limits``; its summary dict."""
    with tempfile.TemporaryDirectory(prefix="lb-") as tmp:
        out = Path(tmp) / "result.json"
        cmd = [
            sys.executable,
            "-m",
            "benchmark.leaderboard.worker",
            "--player",
            player,
            "--track",
            track,
            "--kind",
            kind,
            "--max-houses",
            str(limits.max_houses),
            "--workers",
            str(workers),
            "--out",
            str(out),
        ]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(
                cmd,
                capture_output=True,
                text=True,
                timeout=limits.wall_s,
                preexec_fn=_limit_memory(limits.memory_bytes) if limits.memory_bytes else None,
                env={**os.environ, "PYTHONHASHSEED": "0"},
            )
        except subprocess.TimeoutExpired:
            raise LeaderboardError(
                f"evaluation of {player} on {track} passed the {limits.wall_s:.0f} s limit: no row written"
            ) from None
        if proc.returncode != 0 or not out.exists():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            raise LeaderboardError(
                f"evaluation of {player} on {track} failed (exit {proc.returncode}): "
                + " | ".join(tail)
                + "; no row written"
            )
        doc = json.loads(out.read_text())
        doc["eval_wall_s"] = time.perf_counter() - t0
        return doc


def submit(
    db: str | Path, onnx_file: str | Path, name: str, track: str, limits: Limits = Limits(), workers: int = 0
) -> int:
    """Validate, score and record a submission; returns its row id."""
    if track not in TRACKS:
        raise LeaderboardError(f"unknown track {track!r} (known: {', '.join(TRACKS)})")
    if not name or len(name) > 80:
        raise LeaderboardError("a submission needs a name of 1-80 characters")
    sub = validate(onnx_file)
    con = connect(db)
    try:
        dup = existing(con, sub.sha256, track)
        if dup is not None:
            raise LeaderboardError(
                f"{onnx_file} is already on the {track} track as row {dup['id']} "
                f"({dup['name']!r}, {dup['submitted_at']}): identical file (sha256 "
                f"{sub.sha256[:12]})"
            )
        if track == "hidden":
            hidden_seed()  # fail before the evaluation, not inside it
        doc = score_in_worker(str(Path(onnx_file).resolve()), track, sub.kind, limits, workers)
        return insert_row(con, name, track, sub.sha256, sub.kind, doc, baseline=False)
    finally:
        con.close()


def add_baselines(
    db: str | Path,
    track: str,
    players=("circ27", "random", "infogain", "oracle"),
    limits: Limits = Limits(),
    workers: int = 0,
) -> list[int]:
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
            ids.append(insert_row(con, p, track, sha, "discrete", doc, baseline=True))
    finally:
        con.close()
    return ids
