"""The leaderboard service under load: submissions scored per minute with 1 and 2 job runners on a
small track (gennbv, ``--max-houses``), the 2-runner rate as a ratio of the 1-runner one measured
in the same run, and ``/healthz`` latency (median, p99) while 20 uploads arrive at once.

    python perf/leaderboard_service.py [--submissions 12] [--max-houses 1]
"""
from __future__ import annotations

import argparse
import json
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from benchmark.leaderboard import client, jobs
from groundwork.machine import cpu_model


def policy_file(path: Path, tag: int, mib: int = 4) -> Path:
    """A valid discrete ONNX policy (always action ``tag % 6``), distinct per ``tag``, padded to
    about ``mib`` MiB (the size of a trained network) by a weight it does not use."""
    obs = helper.make_tensor_value_info("obs", TensorProto.UINT8, ["N", 6, 84, 84])
    action = helper.make_tensor_value_info("action", TensorProto.INT64, ["N"])
    inits = [numpy_helper.from_array(np.array([1, 2, 3], np.int64), "axes"),
             numpy_helper.from_array(np.array(0.0, np.float32), "zero"),
             numpy_helper.from_array(np.array(float(tag % 6), np.float32), "a"),
             numpy_helper.from_array(np.full(mib * 2**18, tag, np.float32), "padding")]
    nodes = [helper.make_node("Cast", ["obs"], ["f"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMean", ["f", "axes"], ["m"], keepdims=0),
             helper.make_node("Mul", ["m", "zero"], ["z"]), helper.make_node("Add", ["z", "a"], ["fa"]),
             helper.make_node("Cast", ["fa"], ["action"], to=TensorProto.INT64)]
    model = helper.make_model(helper.make_graph(nodes, "p", [obs], [action], initializer=inits),
                              opset_imports=[helper.make_opsetid("", 18)], doc_string=f"perf {tag}")
    model.ir_version = 9
    onnx.save(model, str(path))
    return path


def start(db: Path, runners: int, max_houses: int) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "benchmark.cli", "serve", "--db", str(db), "--port", str(port),
                             "--workers", str(runners), "--max-houses", str(max_houses), "--daily-limit", "1000",
                             "--rate-limit", "0"],
                            start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            urllib.request.urlopen(url + "/healthz", timeout=2).read()
            return proc, url
        except OSError:
            time.sleep(0.2)
    raise RuntimeError("the service did not start")


def run(runners: int, n: int, max_houses: int, tmp: Path) -> tuple[float, list[float]]:
    """(submissions scored per minute, /healthz latencies in s during the uploads)."""
    db = tmp / f"lb{runners}.sqlite"
    con = jobs.open_db(db)
    token = jobs.add_token(con, "perf")
    con.close()
    files = [policy_file(tmp / f"r{runners}_{i}.onnx", 100 * runners + i) for i in range(n)]
    proc, url = start(db, runners, max_houses)
    latencies: list[float] = []
    stop = threading.Event()

    def probe():
        while not stop.is_set():
            t = time.perf_counter()
            urllib.request.urlopen(url + "/healthz", timeout=5).read()
            latencies.append(time.perf_counter() - t)
            time.sleep(0.01)

    try:
        prober = threading.Thread(target=probe)
        prober.start()
        t0 = time.perf_counter()
        with ThreadPoolExecutor(20) as pool:
            ids = [g["id"] for g in pool.map(lambda f: client.upload(url, token, f, f.stem, "gennbv"), files)]
        stop.set()
        prober.join()
        pending = set(ids)
        while pending:
            pending = {i for i in pending if client.status(url, token, i)["status"] not in client.FINAL}
            time.sleep(0.2)
        rate = 60.0 * n / (time.perf_counter() - t0)
        got = json.loads(urllib.request.urlopen(url + "/healthz").read())
        assert got["queued"] == 0 and got["running"] == 0
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    return rate, latencies


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--submissions", type=int, default=20)
    ap.add_argument("--max-houses", type=int, default=1)
    args = ap.parse_args()
    print(f"machine: {cpu_model()}")
    with tempfile.TemporaryDirectory() as tmp:
        one, lat1 = run(1, args.submissions, args.max_houses, Path(tmp))
        two, lat2 = run(2, args.submissions, args.max_houses, Path(tmp))
    lat = sorted(lat1 + lat2)
    p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
    print(f"gennbv track, {args.max_houses} house(s) a submission, {args.submissions} submissions: "
          f"1 runner {one:.1f}/min, 2 runners {two:.1f}/min -> {two / one:.2f}x")
    print(f"/healthz during {args.submissions} concurrent uploads of 4 MiB: median "
          f"{1000 * statistics.median(lat):.1f} ms, p99 {1000 * p99:.1f} ms ({len(lat)} requests)")


if __name__ == "__main__":
    main()
