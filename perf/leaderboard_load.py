"""The leaderboard service under many clients: ``--clients`` threads (50), each reading the board
(the JSON rows, the page, the health check) and now and then submitting, for ``--seconds``, while
two job runners score. Prints the reads' p50 and p99 under that load against the same reads by one
client on an idle service (measured in the same run), and the submissions scored a minute under
load against the rate with no readers.

    python perf/leaderboard_load.py [--clients 50] [--seconds 30] [--board 8] [--think 1,3]

The clients run in this process (threads, standard library only), on the same cores as the
service, as a load generator on one machine does; the figures are for the service and its load
together.
"""
from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from leaderboard_service import policy_file, start  # noqa: E402

from benchmark.leaderboard import client, jobs  # noqa: E402
from groundwork.machine import cpu_model  # noqa: E402

READS = ("/api/v1/leaderboard?track=gennbv", "/", "/healthz")


def _get(url: str) -> float:
    t = time.perf_counter()
    with urllib.request.urlopen(url, timeout=30) as r:
        r.read()
    return time.perf_counter() - t


def pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))]


def wait_scored(db: Path) -> None:
    """Until the queue is empty (the database's counts: the jobs are several tokens')."""
    con = jobs.open_db(db)
    try:
        while (c := jobs.counts(con))["queued"] + c["running"]:
            time.sleep(0.25)
    finally:
        con.close()


def idle_reads(url: str, n: int) -> dict[str, list[float]]:
    return {path: [_get(url + path) for _ in range(n)] for path in READS}


def scored(db: Path) -> int:
    con = jobs.open_db(db)
    try:
        return jobs.counts(con)["scored"]
    finally:
        con.close()


def loaded(url: str, tokens: list[str], tmp: Path, clients: int, seconds: float, think: tuple[float, float],
           seed: int) -> tuple[dict[str, list[float]], list[float], int]:
    """(read latencies by path, upload latencies, failed requests) of ``clients`` threads for
    ``seconds``: each submits one policy at a random moment of the first third (more than two
    runners score in the whole window, so that they are busy throughout) and reads the rest of
    the time, waiting ``think`` (lo, hi) seconds between two requests."""
    lat: dict[str, list[float]] = {p: [] for p in READS}
    uploads: list[float] = []
    errors = [0]
    lock = threading.Lock()
    t0 = time.monotonic()
    stop = t0 + seconds

    def one(k: int) -> None:
        rng = random.Random(seed * 1000 + k)
        submit_at = t0 + rng.uniform(0.0, seconds / 3)
        f = policy_file(tmp / f"load_{k}.onnx", 10_000 + k, mib=1)
        while time.monotonic() < stop:
            try:
                if submit_at is not None and time.monotonic() >= submit_at:
                    t = time.perf_counter()
                    client.upload(url, tokens[k], f, f.stem, "gennbv")
                    with lock:
                        uploads.append(time.perf_counter() - t)
                    submit_at = None
                else:
                    path = rng.choice(READS)
                    dt = _get(url + path)
                    with lock:
                        lat[path].append(dt)
            except (OSError, client.ServiceError):
                with lock:
                    errors[0] += 1
            time.sleep(rng.uniform(*think))

    threads = [threading.Thread(target=one, args=(k,)) for k in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return lat, uploads, errors[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--board", type=int, default=8, help="rows on the board before the load")
    ap.add_argument("--think", default="1,3", help="LO,HI: seconds a client waits between two requests (a "
                    "person reading the board; 0,0.2 is a stress test)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    think = tuple(float(x) for x in args.think.split(","))
    print(f"machine: {cpu_model()}")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        db = tmp / "lb.sqlite"
        con = jobs.open_db(db)
        tokens = [jobs.add_token(con, f"client{k}") for k in range(args.clients)]
        con.close()
        proc, url = start(db, 2, 1)
        try:
            t0 = time.perf_counter()
            for i in range(args.board):
                client.upload(url, tokens[0], policy_file(tmp / f"b{i}.onnx", i, mib=1), f"row {i}", "gennbv")
            wait_scored(db)
            quiet_rate = 60.0 * args.board / (time.perf_counter() - t0)
            idle = idle_reads(url, 20)
            before, t1 = scored(db), time.perf_counter()
            lat, uploads, errors = loaded(url, tokens, tmp, args.clients, args.seconds, think, args.seed)
            busy_rate = 60.0 * (scored(db) - before) / (time.perf_counter() - t1)
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    every_idle = [x for v in idle.values() for x in v]
    every = [x for v in lat.values() for x in v]
    print(f"{args.clients} clients for {args.seconds:g} s, {think[0]:g}-{think[1]:g} s between requests, "
          f"2 runners scoring, a board of {args.board} rows (gennbv, 1 house a submission): {len(every)} reads, "
          f"{len(uploads)} uploads, {errors} failed requests")
    for path in READS:
        xs, ref = lat[path], idle[path]
        if xs:
            p50, p99, ref50 = statistics.median(xs), pct(xs, 0.99), statistics.median(ref)
            print(f"  GET {path:34s} p50 {1000 * p50:7.1f} ms  p99 {1000 * p99:7.1f} ms"
                  f"  (idle p50 {1000 * ref50:6.1f} ms: p99 {p99 / ref50:.1f}x)")
    print(f"  all reads: p50 {1000 * statistics.median(every):.1f} ms, p99 {1000 * pct(every, 0.99):.1f} ms "
          f"(idle p50 {1000 * statistics.median(every_idle):.1f} ms)")
    print(f"  POST /api/v1/submissions (1 MiB)      p50 {1000 * statistics.median(uploads):7.1f} ms  "
          f"p99 {1000 * pct(uploads, 0.99):7.1f} ms")
    print(f"  scored: {busy_rate:.1f} submissions a minute under load, {quiet_rate:.1f} with no readers "
          f"-> {busy_rate / quiet_rate:.2f}x")


if __name__ == "__main__":
    main()
