"""Scoring a submission: validate it, score it in a child process under a wall-time and an
address-space limit, and only then insert its row, in one transaction. Baselines are rows too.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from benchmark.leaderboard.db import LeaderboardError, connect, existing, insert_row
from benchmark.leaderboard.submission import (
    ALLOCATION_FAILURES,
    EXIT_REFUSED,
    MAX_BYTES,
    SubmissionError,
    check_size,
    name_problem,
)
from benchmark.scoring.ceilings import load_ceilings
from benchmark.tracks import OPERATOR_TRACKS, TRACKS, operator_seed
from groundwork.atomic import sha256_file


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


class Refused(LeaderboardError):
    """A submission that broke a rule or a limit (as opposed to one the service failed to score)."""


def progress_path(out: str | Path) -> Path:
    """Where an evaluation process keeps its progress, beside its result file: ``{"done", "total"}``
    houses."""
    return Path(str(out) + ".progress")


def _report(path: Path, progress: Callable[[int, int], None] | None, seen):
    """Call ``progress`` if the child's progress file says something new; what it says."""
    if progress is None or not path.exists():
        return seen
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError):
        return seen
    now = (int(doc["done"]), int(doc["total"]))
    if now != seen:
        progress(*now)
    return now


def score_in_worker(player: str, track: str, kind: str, limits: Limits, workers: int = 0,
                    validate_file: bool = False, progress: Callable[[int, int], None] | None = None,
                    sensor: str | None = None) -> dict:
    """Run :mod:`benchmark.leaderboard.worker` in a child process (its own process group) under
    ``limits``; its result dict. ``validate_file``: the child checks the submitted file first
    (a :class:`~benchmark.leaderboard.submission.SubmissionError` if it breaks a rule). Past the
    time limit the whole group is killed: :class:`Refused`, as for the memory limit.
    ``progress(done, total)`` is called as the houses scored so far change."""
    with tempfile.TemporaryDirectory(prefix="lb-") as tmp:
        out = Path(tmp) / "result.json"
        cmd = [sys.executable, "-m", "benchmark.leaderboard.worker", "--player", player, "--track", track,
               "--kind", kind, "--max-houses", str(limits.max_houses), "--workers", str(workers), "--out", str(out)]
        if validate_file:
            cmd.append("--validate")
        if sensor:
            cmd += ["--sensor", sensor]
        t0 = time.perf_counter()
        # the child's output goes to files: polled for progress, a pipe it filled would block it
        with open(Path(tmp) / "stdout", "w+") as so, open(Path(tmp) / "stderr", "w+") as se:
            proc = subprocess.Popen(cmd, stdout=so, stderr=se, text=True, start_new_session=True,
                                    env={**os.environ, "PYTHONHASHSEED": "0"},
                                    preexec_fn=_limit_memory(limits.memory_bytes) if limits.memory_bytes else None)
            seen = None
            try:
                while proc.poll() is None:
                    if time.perf_counter() - t0 > limits.wall_s:
                        raise Refused(f"evaluation of {player} on {track} passed the time limit of "
                                      f"{limits.wall_s:g} s: no row written")
                    seen = _report(progress_path(out), progress, seen)
                    time.sleep(0.2)
                _report(progress_path(out), progress, seen)
            finally:
                _kill_group(proc)   # past the limit, or evaluation processes it started that are left
            so.seek(0)
            se.seek(0)
            stdout, stderr = so.read(), se.read()
        doc = json.loads(out.read_text()) if out.exists() else None
        if doc is not None and "refused" in doc:
            if proc.returncode == EXIT_REFUSED:
                raise SubmissionError(player, doc["refused"])
            raise Refused(f"evaluation of {player} on {track}: {doc['refused']} "
                          f"of {limits.memory_bytes / 2**30:g} GiB; no row written")
        if proc.returncode != 0 or doc is None:
            text = (stderr or stdout).strip()
            if any(m in text for m in ALLOCATION_FAILURES):
                raise Refused(f"evaluation of {player} on {track} hit the memory limit of "
                              f"{limits.memory_bytes / 2**30:g} GiB: no row written")
            tail = text.splitlines()[-3:]
            raise LeaderboardError(f"evaluation of {player} on {track} failed (exit {proc.returncode}): "
                                   + " | ".join(tail) + "; no row written")
        doc["eval_wall_s"] = time.perf_counter() - t0
        return doc


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def check_submission(path: str | Path, name: str, track: str, max_bytes: int = MAX_BYTES) -> str:
    """The checks that need not run the file (track, name, size); its sha256."""
    if track not in TRACKS:
        raise LeaderboardError(f"unknown track {track!r} (known: {', '.join(TRACKS)})")
    problem = name_problem(name)
    if problem:
        raise LeaderboardError(problem)
    p = Path(path)
    check_size(p, max_bytes)
    return sha256_file(p)


def submit(
    db: str | Path, onnx_file: str | Path, name: str, track: str, limits: Limits = Limits(), workers: int = 0,
    declared: dict | None = None, sensor: str | None = None,
) -> int:
    """Validate, score and record a submission; returns its row id. The checks that run the
    model (its test forward pass included) and the scoring run in a child process under
    ``limits``. ``declared``: the training budget it states
    (:func:`~benchmark.leaderboard.submission.declared_budget`); ``sensor``: what it sees through
    (default: its card's, else gray)."""
    sha = check_submission(onnx_file, name, track)
    con = connect(db)
    try:
        dup = existing(con, sha, track)
        if dup is not None:
            raise LeaderboardError(
                f"{onnx_file} is already on the {track} track as row {dup['id']} "
                f"({dup['name']!r}, {dup['submitted_at']}): identical file (sha256 "
                f"{sha[:12]})"
            )
        if track in OPERATOR_TRACKS:
            operator_seed(track)  # fail before the evaluation, not inside it
        load_ceilings(track)
        doc = score_in_worker(str(Path(onnx_file).resolve()), track, "discrete", limits, workers, validate_file=True,
                              sensor=sensor)
        return insert_row(con, name, track, sha, doc["kind"], doc, baseline=False, declared=declared)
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
    load_ceilings(track)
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
