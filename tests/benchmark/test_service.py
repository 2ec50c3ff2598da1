"""``benchmark serve``: a real uvicorn on 127.0.0.1, its job runners, the client. Concurrent uploads
each scored once; a runner SIGKILLed mid-score; a restart with jobs queued; a forward pass that
never ends and one that wants unbounded memory, refused by their limits while /healthz answers;
401, 404, 409, 413, 422, 429; a name holding HTML; the page in headless Chromium."""
import os
import signal
import statistics
import subprocess
import threading
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from benchmark.leaderboard import client, jobs
from tests.benchmark.onnx_models import constant_policy, endless_policy, memory_hog_policy
from tests.benchmark.service import TIME_LIMIT, Service, expect, free_port, result_rows, wait_final


@pytest.mark.slow
def test_the_service_end_to_end(tmp_path, monkeypatch, gennbv_house_built):
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    alice, bob = jobs.add_token(con, "alice"), jobs.add_token(con, "bob")
    con.close()
    files = [constant_policy(tmp_path / f"p{i}.onnx", i % 6, tag=str(i)) for i in range(20)]
    svc = Service(db).start()
    try:
        url = svc.url
        # refusals before any scoring
        assert "valid token" in expect(401, client.upload, url, "not-a-token", files[0], "x", "gennbv")
        expect(422, client.upload, url, alice, files[0], "x", "no-such-track")
        expect(422, client.upload, url, alice, files[0], "", "gennbv")
        big = tmp_path / "big.onnx"
        big.write_bytes(b"\0" * (2 * 2**20))
        assert "over the 1 MiB limit" in expect(413, client.upload, url, alice, big, "big", "gennbv")
        assert not list((db.parent / "submissions").glob("*")), "a part of the refused upload was kept"

        # 20 concurrent uploads, one with a name that holds HTML, each scored exactly once
        names = [f"policy {i}" for i in range(20)]
        names[7] = "<script>alert('x')</script> & <b>bold</b>"
        latencies = []
        stop = threading.Event()

        def probe():
            while not stop.is_set():
                t = time.perf_counter()
                with urllib.request.urlopen(url + "/healthz", timeout=5) as r:
                    r.read()
                latencies.append(time.perf_counter() - t)
                time.sleep(0.05)

        prober = threading.Thread(target=probe)
        prober.start()
        with ThreadPoolExecutor(20) as pool:
            got = list(pool.map(lambda k: client.upload(url, alice, files[k], names[k], "gennbv"), range(20)))
        stop.set()
        prober.join()
        assert all(g["status"] == "queued" for g in got) and len({g["id"] for g in got}) == 20
        assert max(latencies) < 1.0, f"/healthz took {max(latencies):.2f} s during the uploads"
        print(f"/healthz during 20 uploads: median {1000 * statistics.median(latencies):.1f} ms, "
              f"max {1000 * max(latencies):.1f} ms")
        ids = [g["id"] for g in got]
        expect(409, client.upload, url, alice, files[0], "again", "gennbv")
        assert "no submission" in expect(404, client.status, url, bob, ids[0])
        done = wait_final(url, alice, ids, timeout=600)
        assert all(st["status"] == "scored" for st in done.values()), done
        rows = result_rows(db)
        assert len(rows) == 20 and sorted(r["id"] for r in rows) == sorted(st["row"] for st in done.values())
        board = client.leaderboard(url, "gennbv")
        assert len(board) == 20 and isinstance(board[0]["curve"], list)
        page = urllib.request.urlopen(url + "/").read().decode()
        assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; &lt;b&gt;bold&lt;/b&gt;" in page
        assert "<script>alert(" not in page and "1 of 50 houses" in page

        # a forward pass that never ends and one that wants unbounded memory: refused by their limits
        t0 = time.monotonic()
        endless = client.upload(url, alice, endless_policy(tmp_path / "endless.onnx"), "endless", "gennbv")["id"]
        hog = client.upload(url, alice, memory_hog_policy(tmp_path / "hog.onnx"), "hog", "gennbv")["id"]
        slow = []
        while client.status(url, alice, endless)["status"] not in client.FINAL:
            t = time.perf_counter()
            urllib.request.urlopen(url + "/healthz", timeout=5).read()
            slow.append(time.perf_counter() - t)
            time.sleep(0.2)
        assert time.monotonic() - t0 < TIME_LIMIT + 15 and max(slow) < 1.0
        final = wait_final(url, alice, [endless, hog], timeout=TIME_LIMIT + 60)
        assert final[endless]["status"] == "refused" and "time limit" in final[endless]["reason"]
        assert final[hog]["status"] == "refused" and "memory limit" in final[hog]["reason"]
        # the token's daily limit (24): 22 used, 2 left
        extra = [client.upload(url, alice, constant_policy(tmp_path / f"x{i}.onnx", 1, f"x{i}"), f"x{i}",
                               "gennbv")["id"] for i in range(2)]
        assert "limit" in expect(429, client.upload, url, alice, constant_policy(tmp_path / "y.onnx", 1, "y"), "y",
                                 "gennbv")

        # a runner SIGKILLed mid-score: its job is claimed again when the lease runs out, scored once
        deadline = time.monotonic() + 60
        while client.status(url, alice, extra[0])["status"] != "running" and time.monotonic() < deadline:
            time.sleep(0.05)
        con = jobs.open_db(db)
        holder = jobs.get(con, extra[0])["worker"]
        con.close()
        os.kill(int(holder.rsplit(":", 1)[1]), signal.SIGKILL)
        done = wait_final(url, alice, extra, timeout=300)
        assert all(st["status"] == "scored" for st in done.values())
        con = jobs.open_db(db)
        assert jobs.get(con, extra[0])["tries"] >= 2
        con.close()
        assert len(result_rows(db)) == 22
    finally:
        svc.stop()

    # a server stopped with jobs queued loses none of them
    svc = Service(db, workers=1, daily_limit=100)
    svc.start()
    try:
        queued = [client.upload(svc.url, bob, constant_policy(tmp_path / f"r{i}.onnx", 2, f"r{i}"), f"r{i}",
                                "gennbv")["id"] for i in range(2)]
        # killed outright, the server cannot stop its runners: they see it gone and stop themselves
        orphans = svc.runners()
        assert orphans
        svc.proc.send_signal(signal.SIGKILL)
        svc.proc.wait()
        deadline = time.monotonic() + 60   # a runner mid-job finishes that job first
        while time.monotonic() < deadline and any(_alive(pid) for pid in orphans):
            time.sleep(0.2)
        assert not [pid for pid in orphans if _alive(pid)]
    finally:
        svc.stop(signal.SIGKILL)
    con = jobs.open_db(db)
    assert {jobs.get(con, i)["status"] for i in queued} <= {"queued", "running", "scored"}
    con.close()
    svc = Service(db, workers=1, daily_limit=100).start()
    try:
        done = wait_final(svc.url, bob, queued, timeout=300)
        assert all(st["status"] == "scored" for st in done.values())
        assert len(result_rows(db)) == 24
        _page_shows_row(tmp_path, svc.url, "r1")
    finally:
        svc.stop()


def _alive(pid: int) -> bool:
    """Whether a process runs: a zombie (exited, not yet reaped by whoever adopted it) does not."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _page_shows_row(tmp_path: Path, url: str, name: str) -> None:
    from tests.benchmark.test_benchmark import _chromium

    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is needed for this test in CI (make setup installs it)")
        pytest.skip("no chromium on this machine")
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run([browser, *flags, "--dump-dom", url + "/"], capture_output=True, text=True,
                         timeout=120).stdout
    assert f'data-v="{name}"' in dom and '<b id="queued">0</b>' in dom


def test_token_cli_prints_the_token_alone_and_keeps_its_digest(tmp_path, capsys):
    from benchmark.cli import main

    db = tmp_path / "lb.sqlite"
    assert main(["token", "add", "carol", "--db", str(db)]) == 0
    token = capsys.readouterr().out.strip()
    assert len(token) >= 40 and "\n" not in token
    con = jobs.open_db(db)
    assert jobs.token_owner(con, token) == "carol"
    stored = [tuple(r) for r in con.execute("SELECT * FROM tokens")]
    assert token not in repr(stored)
    con.close()
    assert main(["token", "add", "carol", "--db", str(db)]) == 2     # a name is one token
    assert main(["token", "revoke", "carol", "--db", str(db)]) == 0
    con = jobs.open_db(db)
    assert jobs.token_owner(con, token) is None
    con.close()


def test_jobs_are_claimed_once_and_fail_after_three_lost_leases(tmp_path):
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    a = jobs.enqueue(con, "a", "gennbv", "sha-a", "alice", "/nowhere")
    b = jobs.enqueue(con, "b", "gennbv", "sha-b", "alice", "/nowhere")
    first, second = jobs.claim(con, "w1", 0.2), jobs.claim(con, "w2", 0.2)
    assert {first["id"], second["id"]} == {a, b} and jobs.claim(con, "w3", 0.2) is None
    for k in range(2):        # the lease of job a runs out twice more: claimed again each time
        time.sleep(0.25)
        jobs.claim(con, f"again{k}", 0.2)
    time.sleep(0.25)
    jobs.claim(con, "late", 0.2)
    job = jobs.get(con, a)
    assert job["status"] == "failed" and "3 times" in job["reason"]
    # a worker that lost its lease cannot end the job
    assert not jobs.finish(con, a, "w1", "scored")
    con.close()


def test_bad_uploads_are_answered_in_one_line_not_a_server_error(tmp_path, monkeypatch):
    monkeypatch.delenv("HOUSES3K_HIDDEN_SEED", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))   # the server's operator config: none
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    token = jobs.add_token(con, "alice")
    con.close()
    onnx = tmp_path / "p.onnx"
    onnx.write_bytes(b"\x08\x07" * 64)
    svc = Service(db, workers=1).start()
    try:
        msg = expect(422, client.upload, svc.url, token, onnx, "n" * 5000, "geometry")
        assert "'name' is over 1024 bytes" in msg
        # a track this service cannot score is not in its schema's enum: refused as a bad field
        msg = expect(422, client.upload, svc.url, token, onnx, "ok", "hidden")
        assert "the hidden track is closed on this service" in msg and "this service scores: geometry" in msg
        msg = expect(422, client.upload, svc.url, token, onnx, "ok", "geometry", {"sensor": "sonar"})
        assert "sensor must be one of gray, depth" in msg
        msg = expect(422, client.upload, svc.url, token, onnx, "ok", "geometry", {"sensr": "depth"})
        assert "unknown field 'sensr'" in msg and "sensor" in msg
    finally:
        svc.stop()
    down = f"http://127.0.0.1:{free_port()}"
    msg = expect(0, client.upload, down, token, onnx, "ok", "geometry")
    assert msg.startswith(f"cannot reach the leaderboard service at {down}/") and "answered" not in msg


def test_a_job_reports_the_houses_it_has_scored(tmp_path, gennbv_house_built):
    from benchmark.leaderboard.runner import run_job
    from benchmark.leaderboard.scoring import Limits

    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    job_id = jobs.enqueue(con, "constant", "gennbv", "ab" * 32, "alice", str(constant_policy(tmp_path / "c.onnx", 0)))
    job = jobs.claim(con, "runner-1", 30.0)
    assert job["id"] == job_id and job["houses_done"] is None
    seen = []
    real = jobs.set_progress

    def spy(c, i, w, done, total):
        seen.append((done, total))
        real(c, i, w, done, total)

    jobs.set_progress = spy
    try:
        assert run_job(db, job, "runner-1", Limits(wall_s=TIME_LIMIT, memory_bytes=3 * 2**30, max_houses=2), 30.0) \
            == "scored"
    finally:
        jobs.set_progress = real
    assert seen[0] == (0, 2) and seen[-1] == (2, 2)
    after = jobs.get(con, job_id)
    assert (after["houses_done"], after["houses_total"]) == (2, 2)
    con.close()


def test_a_job_is_scored_through_the_sensor_its_upload_named(tmp_path, gennbv_house_built):
    from benchmark.leaderboard.runner import run_job
    from benchmark.leaderboard.scoring import Limits
    from tests.benchmark.onnx_models import brightness_policy

    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    for sensor, name in (("depth", "sees depth"), (None, "sees gray")):
        policy = brightness_policy(tmp_path / f"{name}.onnx")
        declared = {"sensor": sensor} if sensor else {}
        job_id = jobs.enqueue(con, name, "gennbv", f"{len(name):02d}" * 32, "alice", str(policy), declared)
        job = jobs.claim(con, "runner-1", 30.0)
        assert job["id"] == job_id and job["sensor"] == sensor
        assert run_job(db, job, "runner-1", Limits(wall_s=TIME_LIMIT, memory_bytes=3 * 2**30, max_houses=1),
                       30.0) == "scored"
    con.close()
    rows = {r["name"]: r for r in result_rows(db)}
    assert (rows["sees depth"]["sensor"], rows["sees gray"]["sensor"]) == ("depth", "gray")
    assert rows["sees depth"]["auc_30"] != rows["sees gray"]["auc_30"]   # another sensor, another path
