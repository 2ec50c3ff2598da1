"""Faults at the worst moment: the server killed while an upload streams in, the disk full while a
runner writes a result, the database copied while jobs run. Nothing lost, nothing stored twice."""
import os
import signal
import socket
import sqlite3
import subprocess
import threading
import time
from pathlib import Path

import pytest

from benchmark.leaderboard import client, jobs
from benchmark.leaderboard.backup import BackupError, backup, restore
from tests.benchmark.onnx_models import constant_policy
from tests.benchmark.service import TIME_LIMIT, Service, expect, result_rows, wait_final


def _half_upload(url: str, token: str, payload: bytes, sent: int) -> socket.socket:
    """A socket that has sent the headers and the first ``sent`` bytes of a multipart upload of
    ``payload`` (declared whole in Content-Length), and waits."""
    boundary = "halfway"
    head = (f'--{boundary}\r\nContent-Disposition: form-data; name="name"\r\n\r\nhalf\r\n'
            f'--{boundary}\r\nContent-Disposition: form-data; name="track"\r\n\r\ngennbv\r\n'
            f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="p.onnx"\r\n\r\n').encode()
    body = head + payload + f"\r\n--{boundary}--\r\n".encode()
    host, port = url.removeprefix("http://").split(":")
    s = socket.create_connection((host, int(port)), timeout=10)
    request = (f"POST /api/v1/submissions HTTP/1.1\r\nHost: {host}\r\nAuthorization: Bearer {token}\r\n"
               f"Content-Type: multipart/form-data; boundary={boundary}\r\nContent-Length: {len(body)}\r\n\r\n")
    s.sendall(request.encode() + body[:len(head) + sent])
    return s


@pytest.mark.slow
def test_a_server_killed_mid_upload_keeps_nothing_and_takes_the_retry_once(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    db = tmp_path / "lb.sqlite"
    con = jobs.open_db(db)
    token = jobs.add_token(con, "alice")
    con.close()
    policy = constant_policy(tmp_path / "p.onnx", 2)
    uploads = db.parent / "submissions"
    svc = Service(db, workers=0).start()
    try:
        sock = _half_upload(svc.url, token, policy.read_bytes(), sent=100)
        deadline = time.monotonic() + 10
        while not list(uploads.glob("*.part")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert list(uploads.glob("*.part")), "the server never started writing the upload"
        svc.proc.send_signal(signal.SIGKILL)   # mid-body: no answer, no clean-up
        svc.proc.wait()
        sock.close()
        # a client whose upload is cut off is told to send it again
        msg = expect(0, client.upload, svc.url, token, policy, "p", "gennbv")
        assert "cannot reach the leaderboard service" in msg
    finally:
        svc.stop(signal.SIGKILL)
    assert jobs.counts(jobs.open_db(db))["queued"] == 0
    svc = Service(db, workers=0).start()   # the same database and folder, restarted
    try:
        assert not list(uploads.glob("*.part")), "the half upload was kept"
        first = client.upload(svc.url, token, policy, "p", "gennbv")
        assert first["status"] == "queued"
        assert "already submitted" in expect(409, client.upload, svc.url, token, policy, "p", "gennbv")
    finally:
        svc.stop()
    con = jobs.open_db(db)
    rows = con.execute("SELECT id, path FROM submissions").fetchall()
    con.close()
    assert [r["id"] for r in rows] == [first["id"]] and sorted(p.name for p in uploads.iterdir()) == \
        [Path(rows[0]["path"]).name]


def test_a_connection_dropped_mid_request_is_answered_with_send_it_again(tmp_path):
    """A server that reads part of the upload and hangs up: the client's error says what to do."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def hang_up():
        c, _ = srv.accept()
        c.recv(1000)
        c.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")   # a reset
        c.close()

    t = threading.Thread(target=hang_up)
    t.start()
    big = tmp_path / "big.onnx"
    big.write_bytes(os.urandom(8 * 2**20))   # more than the socket buffers: the server hangs up mid-send
    try:
        msg = expect(0, client.upload, f"http://127.0.0.1:{srv.getsockname()[1]}", "t", big, "p", "gennbv")
    finally:
        t.join()
        srv.close()
    assert "dropped the connection before it answered" in msg and msg.endswith("send the request again"), msg


def _mount_small_disk(where: Path, mib: int) -> None:
    where.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={mib}m", "tmpfs", str(where)], capture_output=True)
    if p.returncode != 0:
        pytest.skip(f"a full disk needs a small file system: mount -t tmpfs failed ({p.stderr.decode().strip()})")


def _fill(where: Path) -> Path:
    """A file that takes every free byte of ``where``'s file system."""
    filler = where / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        for size in (65536, 512, 1):
            try:
                while True:
                    os.write(fd, b"\0" * size)
            except OSError:
                pass
    finally:
        os.close(fd)
    return filler


@pytest.mark.slow
@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small file system needs root")
def test_a_full_disk_during_the_result_write_holds_the_result_until_space_returns(tmp_path, gennbv_house_built):
    from benchmark.leaderboard import runner
    from benchmark.leaderboard.scoring import Limits

    disk = tmp_path / "disk"
    _mount_small_disk(disk, 8)
    try:
        db = disk / "lb.sqlite"
        con = jobs.open_db(db)
        job_id = jobs.enqueue(con, "constant", "gennbv", "cd" * 32, "alice",
                              str(constant_policy(tmp_path / "c.onnx", 0)))
        job = jobs.claim(con, "runner-1", 30.0)
        # con stays open, as the server's and the runners' do: SQLite keeps the WAL index then
        filler = _fill(disk)
        attempts, real = [], jobs.finish

        def watched(*a, **kw):
            try:
                return real(*a, **kw)
            except sqlite3.OperationalError as exc:
                attempts.append(str(exc))
                raise

        out: dict = {}
        jobs.finish = watched
        try:
            limits = Limits(wall_s=TIME_LIMIT, memory_bytes=3 * 2**30, max_houses=1)
            worker = threading.Thread(target=lambda: out.update(status=runner.run_job(
                db, job, "runner-1", limits, 30.0, full_disk_retry_s=0.2)))
            worker.start()
            deadline = time.monotonic() + TIME_LIMIT + 30
            while len(attempts) < 2 and time.monotonic() < deadline:
                time.sleep(0.1)
            assert len(attempts) >= 2 and "full" in attempts[0], attempts
            # while the disk is full: the database is whole, the job still this runner's, no row
            check = sqlite3.connect(db)
            assert check.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
            assert check.execute("SELECT COUNT(*) FROM results").fetchone()[0] == 0
            assert check.execute("SELECT status, worker FROM submissions").fetchone() == ("running", "runner-1")
            check.close()
            filler.unlink()   # space returns
            worker.join(timeout=60)
        finally:
            jobs.finish = real
        assert out.get("status") == "scored"
        assert len(result_rows(db)) == 1 and jobs.get(con, job_id)["status"] == "scored"
        con.close()
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


@pytest.mark.slow
def test_a_backup_taken_while_jobs_run_restores_to_a_database_a_server_starts_on(tmp_path, monkeypatch,
                                                                                 gennbv_house_built):
    monkeypatch.setenv("HOME", str(tmp_path))
    db = tmp_path / "live" / "lb.sqlite"
    con = jobs.open_db(db)
    token = jobs.add_token(con, "alice")
    con.close()
    svc = Service(db, workers=2).start()
    copies = []
    try:
        ids = [client.upload(svc.url, token, constant_policy(tmp_path / f"p{i}.onnx", i % 6, f"t{i}"), f"p{i}",
                             "gennbv")["id"] for i in range(4)]
        stop = threading.Event()

        def back_up():   # over and over while the runners claim, renew and write results
            while not stop.is_set():
                out = tmp_path / "backups" / f"b{len(copies)}.sqlite"
                copies.append((backup(db, out), out))
                time.sleep(0.3)

        t = threading.Thread(target=back_up)
        t.start()
        try:
            done = wait_final(svc.url, token, ids, timeout=600)
        finally:
            stop.set()
            t.join()
        assert all(st["status"] == "scored" for st in done.values())
    finally:
        svc.stop()
    assert len(copies) >= 3
    for counts, out in copies:   # each a whole database of one moment: a row for each scored job, no more
        con = sqlite3.connect(out)
        scored = con.execute("SELECT COUNT(*) FROM submissions WHERE status = 'scored'").fetchone()[0]
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert counts["results"] == scored == con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        con.close()
    assert copies[0][0]["results"] < 4   # the first copy was taken mid-run
    # the last copy restored elsewhere: a server starts on it and shows what was scored
    final = backup(db, tmp_path / "final.sqlite")
    assert final["results"] == 4
    target = tmp_path / "restored" / "lb.sqlite"
    assert restore(tmp_path / "final.sqlite", target)["results"] == 4
    with pytest.raises(BackupError, match="--force"):
        restore(tmp_path / "final.sqlite", target)
    svc = Service(target, workers=0).start()
    try:
        assert len(client.leaderboard(svc.url, "gennbv")) == 4
        assert client.status(svc.url, token, ids[0])["status"] == "scored"   # tokens came along
    finally:
        svc.stop()
    broken = tmp_path / "broken.sqlite"
    broken.write_bytes(b"not a database" * 100)
    with pytest.raises(BackupError, match="not an SQLite database"):
        restore(broken, tmp_path / "other.sqlite")
    assert not (tmp_path / "other.sqlite").exists()


def _children(pid: int, marker: str) -> list[int]:
    """PIDs of ``pid``'s child processes whose command line holds ``marker`` (read from /proc)."""
    out = []
    for proc in Path("/proc").iterdir():
        try:
            ppid = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
            args = (proc / "cmdline").read_bytes().decode(errors="replace")
        except (OSError, ValueError, IndexError):
            continue
        if proc.name.isdigit() and ppid == pid and marker in args:
            out.append(int(proc.name))
    return out


def test_a_server_killed_outright_leaves_no_page_painter_behind(tmp_path, monkeypatch):
    import urllib.request

    import numpy as np

    from benchmark.leaderboard.db import connect, insert_row
    from tests.benchmark.rows import HOUSES, episodes, result_doc

    monkeypatch.setenv("HOME", str(tmp_path))
    db = tmp_path / "lb.sqlite"
    con = connect(db)
    rng = np.random.default_rng(0)
    steps = {h: int(rng.integers(9, 14)) for h in HOUSES}
    insert_row(con, "a", "geometry", "sha-a", "discrete", result_doc(episodes(steps.get)), baseline=False)
    svc = Service(db, workers=0).start()
    try:
        urllib.request.urlopen(svc.url + "/", timeout=60).read()   # the first page: drawn by its reader
        insert_row(con, "b", "geometry", "sha-b", "discrete", result_doc(episodes(lambda h: 8)), baseline=False)
        urllib.request.urlopen(svc.url + "/", timeout=60).read()   # the track redrawn in the painter
        deadline = time.monotonic() + 30
        while not (painters := _children(svc.proc.pid, "multiprocessing")) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert painters, "no painter process was started"
        deadline = time.monotonic() + 60   # the new row shows once the painter has drawn it
        while "data-v='b'" not in urllib.request.urlopen(svc.url + "/", timeout=60).read().decode() and \
                time.monotonic() < deadline:
            time.sleep(0.2)
        assert "data-v='b'" in urllib.request.urlopen(svc.url + "/", timeout=60).read().decode()
        svc.proc.send_signal(signal.SIGKILL)
        svc.proc.wait()
        deadline = time.monotonic() + 10
        while any(Path(f"/proc/{p}").exists() for p in painters) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not [p for p in painters if Path(f"/proc/{p}").exists()], "the painter outlived its server"
    finally:
        svc.stop(signal.SIGKILL)
        con.close()
