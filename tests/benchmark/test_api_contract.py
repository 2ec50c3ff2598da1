"""The service's OpenAPI schema is true: schemathesis, with all its checks, against a real ``benchmark
serve`` (with a token and without), and a client generated from the schema submits a policy.

``FUZZ_EXAMPLES`` sets schemathesis's examples per operation (``make fuzz`` raises it)."""
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmark.leaderboard import jobs
from tests.benchmark.service import Service

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "25"))


def _table(db: Path, table: str) -> list[tuple]:
    con = sqlite3.connect(db)
    try:
        return con.execute(f"SELECT * FROM {table} ORDER BY id").fetchall()
    finally:
        con.close()


def _schemathesis(url: str, report: Path, seed: int, token: str | None) -> tuple[int, str, list[dict]]:
    """One schemathesis run (every check) against ``url``; its exit code, output and HAR entries."""
    cmd = [str(Path(sys.executable).with_name("schemathesis")), "run", f"{url}/openapi.json", "--checks", "all",
           "-n", str(EXAMPLES), "--seed", str(seed), "--no-color", "--generation-database", "none",
           "--report", "har", "--report-har-path", str(report), "-w", "1", "--request-timeout", "20"]
    if token:
        cmd += ["-H", f"Authorization: Bearer {token}"]
    env = {**os.environ, "SCHEMATHESIS_HOOKS": "tests.benchmark.fuzz_hooks", "PYTHONPATH": str(ROOT)}
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    entries = json.loads(report.read_text())["log"]["entries"] if report.exists() else []
    return p.returncode, p.stdout + p.stderr, entries


@pytest.mark.slow
def test_schemathesis_finds_nothing_and_refused_requests_change_no_row(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))   # no operator config: the hidden track is closed
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    token = jobs.add_token(con, "alice")
    con.close()
    svc = Service(db, workers=0, daily_limit=10**6).start()
    try:
        runs = [_schemathesis(svc.url, tmp_path / f"har{i}.json", seed, tok)
                for i, (seed, tok) in enumerate(((1, token), (2, None)))]
    finally:
        svc.stop()
    for rc, out, entries in runs:
        assert rc == 0, out[-4000:]
        assert entries, "schemathesis sent nothing"
        statuses = {e["response"]["status"] for e in entries}
        assert not {s for s in statuses if s >= 500}, out[-4000:]
    said = [line for _, out, _ in runs for line in out.splitlines() if "generated" in line or "dropped" in line]
    print("\n".join(said))
    with_token, without = runs[0][2], runs[1][2]
    assert {e["response"]["status"] for e in without if "/api/v1/submissions" in e["request"]["url"]} <= \
        {401, 404, 405, 422}
    accepted = [e for e in with_token if e["request"]["method"] == "POST" and e["response"]["status"] == 202]
    assert accepted, "no generated submission was accepted: the schema does not say how to submit"
    # every 202 is one queued job, and nothing else of any request was stored
    subs = _table(db, "submissions")
    assert len(subs) == len(accepted) and _table(db, "results") == []
    kept = sorted(p.name for p in (db.parent / "submissions").iterdir())
    con = sqlite3.connect(db)
    want = sorted({Path(r[0]).name for r in con.execute("SELECT path FROM submissions")})
    con.close()
    assert kept == want, "a refused upload left a file behind"


@pytest.mark.slow
def test_a_client_generated_from_the_schema_submits_a_policy(tmp_path, monkeypatch):
    """openapi-python-client builds a client from the served schema; the client, knowing nothing
    of this package, submits an .onnx, reads its status and the board."""
    generator = Path(sys.executable).with_name("openapi-python-client")   # the [test] extra's
    from tests.benchmark.onnx_models import constant_policy

    monkeypatch.setenv("HOME", str(tmp_path))
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    token = jobs.add_token(con, "alice")
    con.close()
    svc = Service(db, workers=0).start()
    try:
        schema = tmp_path / "openapi.json"
        import urllib.request

        schema.write_bytes(urllib.request.urlopen(svc.url + "/openapi.json", timeout=10).read())
        subprocess.run([str(generator), "generate", "--path", str(schema), "--output-path", str(tmp_path / "gen"),
                        "--meta", "none"], check=True, capture_output=True, cwd=tmp_path, timeout=300,
                       env={**os.environ, "PATH": f"{generator.parent}{os.pathsep}{os.environ.get('PATH', '')}"})
        policy = constant_policy(tmp_path / "p.onnx", 3)
        script = f"""
import sys
sys.path.insert(0, {str(tmp_path)!r})
from gen import AuthenticatedClient
from gen.api.default import submit, submission_status, leaderboard
from gen.models import SubmitBody, SubmitBodyTrack
from gen.types import File
c = AuthenticatedClient(base_url={svc.url!r}, token={token!r})
with open({str(policy)!r}, "rb") as fh:
    body = SubmitBody(file=File(payload=fh, file_name="p.onnx"), name="generated client", track=SubmitBodyTrack.GENNBV)
    r = submit.sync_detailed(client=c, body=body)
print(r.status_code, r.parsed.id, r.parsed.status)
st = submission_status.sync(client=c, job_id=r.parsed.id)
print(st.status, st.name)
print(len(leaderboard.sync(client=c)))
"""
        p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    finally:
        svc.stop()
    assert p.returncode == 0, p.stderr[-3000:]
    lines = p.stdout.split("\n")
    assert lines[0].startswith("202 ") and lines[0].endswith(" queued")
    assert lines[1] == "queued generated client" and lines[2] == "0"
    (row,) = _table(db, "submissions")
    assert row[1] == "generated client" and row[2] == "gennbv"
    shutil.rmtree(tmp_path / "gen", ignore_errors=True)


def _request(url: str, token: str | None = None, data: bytes | None = None, ctype: str | None = None):
    import urllib.error
    import urllib.request

    headers = {**({"Authorization": f"Bearer {token}"} if token else {}), **({"Content-Type": ctype} if ctype else {})}
    try:
        with urllib.request.urlopen(urllib.request.Request(url, data=data, headers=headers), timeout=10) as r:
            return r.status, r.headers, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers, json.loads(exc.read())


def test_a_token_over_its_rate_or_its_day_is_told_when_to_come_back(tmp_path, monkeypatch):
    from benchmark.leaderboard import client
    from tests.benchmark.onnx_models import constant_policy

    monkeypatch.setenv("HOME", str(tmp_path))
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    alice, bob = jobs.add_token(con, "alice"), jobs.add_token(con, "bob")
    con.close()
    svc = Service(db, workers=0, daily_limit=1, rate_limit=3).start()
    try:
        sub = client.upload(svc.url, alice, constant_policy(tmp_path / "a.onnx", 1), "a", "gennbv")["id"]
        client.upload(svc.url, bob, constant_policy(tmp_path / "b.onnx", 1, tag="b"), "b", "gennbv")
        with pytest.raises(client.ServiceError) as day:   # the day's one submission is used
            client.upload(svc.url, bob, constant_policy(tmp_path / "c.onnx", 1, tag="c"), "c", "gennbv")
        assert day.value.status == 429 and "try again in" in str(day.value)
        assert 86000 < day.value.retry_after <= 86401   # when the day's oldest submission leaves the window
        answers = [_request(f"{svc.url}/api/v1/submissions/{sub}", alice) for _ in range(3)]
        assert [a[0] for a in answers] == [200, 200, 429]   # the upload was alice's first request
        status, headers, body = answers[-1]
        assert 1 <= int(headers["Retry-After"]) <= 60 and "3 requests a minute" in body["error"]
        # bob has a rate of his own, and reading the board needs no token and has no limit
        assert _request(f"{svc.url}/api/v1/submissions/{sub}", bob)[0] == 404
        assert all(_request(f"{svc.url}/api/v1/leaderboard")[0] == 200 for _ in range(5))
        assert _request(f"{svc.url}/api/v1/submissions/{sub}", bob)[0] == 429   # bob's fourth request in the minute
    finally:
        svc.stop()
    con = jobs.open_db(db)
    assert 86000 < jobs.submit_again_in(con, "bob", 1) <= 86400 and jobs.submit_again_in(con, "bob", 2) == 0
    con.close()


def test_the_request_rate_is_a_sliding_minute():
    from benchmark.leaderboard.rate import RequestRate

    now = [100.0]
    rate = RequestRate(2, clock=lambda: now[0])
    assert [rate.wait_s("a"), rate.wait_s("a"), rate.wait_s("b")] == [0, 0, 0]
    now[0] = 130.2
    assert rate.wait_s("a") == 30            # the first of a's two leaves the window at 160
    now[0] = 160.0
    # both of a's first two have left the window (at 160 exactly): two more, then a minute's wait
    assert [rate.wait_s("a"), rate.wait_s("a"), rate.wait_s("a")] == [0, 0, 60]
    assert RequestRate(0).wait_s("a") == 0
    with pytest.raises(ValueError, match="requests a minute"):
        RequestRate(-1)


def test_the_board_is_built_once_a_change_and_a_dear_part_in_the_background(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from benchmark.leaderboard.cache import ResultsCache, results_state
    from benchmark.leaderboard.db import connect

    con = connect(tmp_path / "lb.sqlite")
    builds = []

    def build(tag, track=None):   # a connection of its own: the background build runs on another thread
        builds.append(tag)
        own = connect(tmp_path / "lb.sqlite")
        try:
            return (tag, results_state(own, track))
        finally:
            own.close()

    def add_row(track):
        con.execute("INSERT INTO results (name, track, sha256, kind, submitted_at, episodes, curve, package_version, "
                    "protocol_version, split_version, dataset_hash) VALUES ('r', ?, ?, 'discrete', 'now', 1, '[]', "
                    "'v', 'p', 's', 'd')", (track, str(len(builds)) + track))

    with ThreadPoolExecutor(1) as pool:
        cache = ResultsCache(background=lambda: pool)
        assert cache.get(con, "a", build, ("a",)) == ("a", (0, 0))
        assert cache.get(con, "a", build, ("a",)) == ("a", (0, 0)) and builds == ["a"]   # unchanged: kept
        add_row("gennbv")
        assert cache.get(con, "a", build, ("a",)) == ("a", (1, 1)) and builds == ["a", "a"]   # a cheap one: now
        def page():
            return cache.get(con, "p", build, ("p", "random"), "random", dear=True)

        # a dear one: the first build is the reader's; after a change the value before, until rebuilt
        assert page() == ("p", (0, 0))
        add_row("gennbv")   # another track's row: nothing to rebuild
        assert page() == ("p", (0, 0)) and builds.count("p") == 1
        add_row("random")
        assert page() == ("p", (0, 0))   # stale, being rebuilt
        deadline = time.monotonic() + 10
        while page()[1] == (0, 0) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert page() == ("p", (1, 3)) and builds.count("p") == 2
    con.close()
