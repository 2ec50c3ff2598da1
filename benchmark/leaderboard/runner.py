"""A job runner of the leaderboard service: ``python -m benchmark.leaderboard.runner --db PATH``.

It claims one queued submission at a time (:func:`benchmark.leaderboard.jobs.claim`), renews
the lease from a heartbeat thread while an evaluation process
(:func:`benchmark.leaderboard.scoring.score_in_worker`) checks and scores the file under the
limits, and ends the job: ``scored`` with its row, ``refused`` with the rule or limit it broke,
``failed`` if the service could not score it. A runner killed mid-job leaves the job's lease to
run out; another runner (or this one, restarted) then claims it again. A runner the server started
is told the server's pid and exits, between jobs, once it is no longer that process's child: a
server killed outright would otherwise leave its runners working the queue beside the ones a
restarted server starts.
"""
from __future__ import annotations

import argparse
import os
import sqlite3
import sys
import threading
import time
from pathlib import Path

from benchmark.leaderboard import jobs
from benchmark.leaderboard.db import DECLARED, LeaderboardError
from benchmark.leaderboard.scoring import Limits, Refused, score_in_worker
from benchmark.leaderboard.submission import SubmissionError
from benchmark.tracks import OPERATOR_TRACKS, operator_seed


def run_job(db: str | Path, job: dict, worker: str, limits: Limits, lease_s: float, eval_workers: int = 1,
            full_disk_retry_s: float = 5.0) -> str:
    """Score one claimed job; the status it ended with ("" if its lease was lost meanwhile). On a
    full disk its result is held, and written once there is space (tried every ``full_disk_retry_s``)."""
    stop = threading.Event()

    def heartbeat() -> None:
        con = jobs.open_db(db)
        try:
            while not stop.wait(lease_s / 3):
                try:
                    if not jobs.renew(con, job["id"], worker, lease_s):
                        return
                except sqlite3.OperationalError as exc:
                    if not jobs.out_of_space(exc):
                        raise
                    # a full disk: no other runner can claim the job either; try again next beat
        finally:
            con.close()

    beat = threading.Thread(target=heartbeat, daemon=True)
    beat.start()
    status, reason, result = "failed", None, None
    con = jobs.open_db(db)   # this thread's: the progress while scoring, then the job's end

    def progress(done: int, total: int) -> None:
        try:
            jobs.set_progress(con, job["id"], worker, done, total)
        except sqlite3.OperationalError as exc:   # progress is for show: a full disk does not stop the scoring
            if not jobs.out_of_space(exc):
                raise

    try:
        try:
            if job["track"] in OPERATOR_TRACKS:
                operator_seed(job["track"])
            doc = score_in_worker(job["path"], job["track"], "discrete", limits, eval_workers, validate_file=True,
                                  progress=progress, sensor=job.get("sensor"))
            status = "scored"
            result = {"name": job["name"], "track": job["track"], "sha": job["sha256"], "kind": doc["kind"],
                      "doc": doc, "baseline": False,
                      "declared": {k: job[k] for k in DECLARED if job.get(k) is not None}}
        except (SubmissionError, Refused) as exc:
            status, reason = "refused", str(exc.problem if isinstance(exc, SubmissionError) else exc)
        except (LeaderboardError, ValueError, OSError) as exc:
            status, reason = "failed", str(exc)
        finally:
            stop.set()
            beat.join()
        return status if finish_when_space(con, job, worker, status, reason, result, full_disk_retry_s) else ""
    finally:
        con.close()


def finish_when_space(con, job: dict, worker: str, status: str, reason: str | None, result: dict | None,
                      retry_s: float = 5.0) -> bool:
    """:func:`jobs.finish`, tried again every ``retry_s`` while the disk is full: the result is held
    here, the database is left as it was (the failed transaction rolled back), and the job is
    ended once space returns (False if its lease was lost meanwhile)."""
    told = False
    while True:
        try:
            return jobs.finish(con, job["id"], worker, status, reason, result)
        except sqlite3.OperationalError as exc:
            if not jobs.out_of_space(exc):
                raise
            if not told:
                print(f"runner {worker}: cannot write submission {job['id']}'s result: {exc} (the database is "
                      f"unchanged; trying again every {retry_s:g} s until there is space)", file=sys.stderr,
                      flush=True)
                told = True
            time.sleep(retry_s)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="benchmark.leaderboard.runner")
    p.add_argument("--db", required=True)
    p.add_argument("--time-limit", type=float, default=3600.0)
    p.add_argument("--memory-limit-gb", type=float, default=16.0)
    p.add_argument("--max-houses", type=int, default=0)
    p.add_argument("--lease-s", type=float, default=30.0, help="a job is claimed again this long after its "
                                                                "runner's last heartbeat")
    p.add_argument("--poll-s", type=float, default=0.5)
    p.add_argument("--eval-workers", type=int, default=1, help="evaluation processes per job")
    p.add_argument("--parent-pid", type=int, default=0,
                   help="exit, between jobs, once this process is no longer the runner's parent (0: never)")
    p.add_argument("--nice", type=int, default=10, help="CPU priority given up by the runner and its evaluations "
                   "(os.nice): scoring is batch work, and the service's requests go first")
    ns = p.parse_args(argv)
    if ns.nice:
        os.nice(ns.nice)
    limits = Limits(wall_s=ns.time_limit, memory_bytes=int(ns.memory_limit_gb * 2**30), max_houses=ns.max_houses)
    worker = f"{os.uname().nodename}:{os.getpid()}"
    con = jobs.open_db(ns.db)
    while True:
        if ns.parent_pid and os.getppid() != ns.parent_pid:
            print(f"runner {worker}: its server (pid {ns.parent_pid}) is gone; stopping", flush=True)
            con.close()
            return 0
        job = jobs.claim(con, worker, ns.lease_s)
        if job is None:
            time.sleep(ns.poll_s)
            continue
        status = run_job(ns.db, job, worker, limits, ns.lease_s, ns.eval_workers)
        print(f"submission {job['id']} ({job['name']!r}, {job['track']}): {status or 'lease lost'}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
