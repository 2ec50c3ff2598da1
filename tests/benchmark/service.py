"""A real ``benchmark serve`` on 127.0.0.1 for the service's tests, and what they ask of it."""
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from benchmark.leaderboard import client

TIME_LIMIT = 45   # a job is two fresh processes (imports, the env, one house): tens of seconds on a busy machine


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Service:
    def __init__(self, db: Path, workers: int = 2, daily_limit: int = 24, rate_limit: int = 0,
                 extra: tuple[str, ...] = ()):
        # no request rate by default: the tests poll their jobs faster than a person would
        self.db, self.workers, self.daily_limit = db, workers, daily_limit
        self.extra = ["--rate-limit", str(rate_limit), *extra]
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc = None

    def start(self) -> "Service":
        cmd = [sys.executable, "-m", "benchmark.cli", "serve", "--db", str(self.db), "--port", str(self.port),
               "--workers", str(self.workers), "--max-houses", "1", "--time-limit", str(TIME_LIMIT),
               "--memory-limit-gb", "3", "--lease-s", "3", "--daily-limit", str(self.daily_limit),
               "--max-upload-mb", "1", *self.extra]
        self.proc = subprocess.Popen(cmd, start_new_session=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(self.url + "/healthz", timeout=2) as r:
                    if json.loads(r.read())["ok"]:
                        return self
            except OSError:
                time.sleep(0.2)
        raise RuntimeError("the service did not start")

    def runners(self) -> list[int]:
        """PIDs of this service's job runners (read from /proc: no pgrep needed)."""
        want = ["-m", "benchmark.leaderboard.runner", "--db", str(self.db)]
        pids = []
        for proc in Path("/proc").iterdir():
            try:
                args = (proc / "cmdline").read_bytes().decode(errors="replace").split("\0")
            except OSError:
                continue
            if proc.name.isdigit() and args[1:5] == want:
                pids.append(int(proc.name))
        return pids

    def stop(self, sig=signal.SIGTERM) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        for pid in self.runners():   # a runner the server did not stop would hold jobs
            os.kill(pid, signal.SIGKILL)


def wait_final(url: str, token: str, ids: list[int], timeout: float) -> dict[int, dict]:
    deadline = time.monotonic() + timeout
    out = {}
    while time.monotonic() < deadline and len(out) < len(ids):
        for i in ids:
            if i not in out:
                st = client.status(url, token, i)
                if st["status"] in client.FINAL:
                    out[i] = st
        time.sleep(0.5)
    assert len(out) == len(ids), f"not finished in {timeout} s: {set(ids) - set(out)}"
    return out


def expect(status: int, fn, *args):
    with pytest.raises(client.ServiceError) as info:
        fn(*args)
    assert info.value.status == status, str(info.value)
    return str(info.value)


def result_rows(db: Path) -> list[sqlite3.Row]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    try:
        return con.execute("SELECT * FROM results ORDER BY id").fetchall()
    finally:
        con.close()
