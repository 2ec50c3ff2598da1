"""``benchmark submit FILE --server URL --token TOKEN``: upload a policy to a leaderboard service and,
with ``wait``, follow it until it is scored or refused. Standard library only (urllib), so a
participant needs nothing beyond the package."""
from __future__ import annotations

import http.client
import itertools
import json
import sys
import time
import urllib.error
import urllib.request
import uuid
from pathlib import Path

FINAL = ("scored", "refused", "failed")


class ServiceError(ValueError):
    """The service answered with an error: its HTTP status and message."""

    def __init__(self, status: int, message: str, retry_after: int | None = None):
        #: a 429's Retry-After: seconds until the service takes the request again
        self.status, self.retry_after = status, retry_after
        # status 0: no answer at all (the server is down or the address is wrong)
        super().__init__(message if status == 0 else f"the leaderboard service answered {status}: {message}")


def _request(req: urllib.request.Request, timeout: float = 120.0) -> dict:
    try:
        with urllib.request.urlopen(req, timeout=timeout) as resp:
            return json.loads(resp.read() or b"{}")
    except urllib.error.HTTPError as exc:
        body = exc.read()
        try:
            message = json.loads(body).get("error", body.decode(errors="replace"))
        except (json.JSONDecodeError, AttributeError):
            message = body.decode(errors="replace")[:300]
        retry = exc.headers.get("Retry-After", "") if exc.headers else ""
        raise ServiceError(exc.code, str(message), int(retry) if retry.isdigit() else None) from None
    except urllib.error.URLError as exc:
        if isinstance(exc.reason, (ConnectionResetError, BrokenPipeError)):   # reached, then cut off
            raise _dropped(req, exc.reason) from None
        raise ServiceError(0, f"cannot reach the leaderboard service at {req.full_url} ({exc.reason})") from None
    except (http.client.HTTPException, ConnectionError, TimeoutError) as exc:
        raise _dropped(req, exc) from None


def _dropped(req: urllib.request.Request, exc: BaseException) -> ServiceError:
    # the service went away mid-request: it commits a submission before it answers 202, so an
    # upload it did not answer is not stored, and sending it again is safe (a copy it did store
    # is answered 409, naming it)
    return ServiceError(0, f"the leaderboard service at {req.full_url} dropped the connection before it answered "
                           f"({type(exc).__name__}: {exc}): send the request again")


def upload(server: str, token: str, path: str | Path, name: str, track: str, declared: dict | None = None) -> dict:
    """POST the file (and the training budget it ``declared``); the service's answer (``{"id", "status"}``)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file")
    boundary = uuid.uuid4().hex
    parts = []
    for key, value in (("name", name), ("track", track), *((k, v) for k, v in (declared or {}).items())):
        parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{key}"\r\n\r\n{value}\r\n'.encode())
    parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{p.name}"\r\n'
                 "Content-Type: application/octet-stream\r\n\r\n".encode() + p.read_bytes() + b"\r\n")
    parts.append(f"--{boundary}--\r\n".encode())
    req = urllib.request.Request(server.rstrip("/") + "/api/v1/submissions", data=b"".join(parts), method="POST",
                                 headers={"Authorization": f"Bearer {token}",
                                          "Content-Type": f"multipart/form-data; boundary={boundary}"})
    return _request(req)


def status(server: str, token: str, job_id: int) -> dict:
    req = urllib.request.Request(f"{server.rstrip('/')}/api/v1/submissions/{job_id}",
                                 headers={"Authorization": f"Bearer {token}"})
    return _request(req, timeout=30.0)


def wait(server: str, token: str, job_id: int, poll_s: float = 1.0, show: bool = True) -> dict:
    """Poll until the submission is scored, refused or failed, with a spinner on a terminal."""
    spin = itertools.cycle("|/-\\")
    t0 = time.monotonic()
    while True:
        try:
            st = status(server, token, job_id)
        except ServiceError as exc:
            if exc.status != 429 or not exc.retry_after:
                raise
            time.sleep(exc.retry_after)   # over the token's request rate: come back when told
            continue
        if st["status"] in FINAL:
            if show:
                print(f"\rsubmission {job_id}: {st['status']}{' ' * 30}", file=sys.stderr)
            return st
        if show:
            done, total = st.get("houses_done"), st.get("houses_total")
            scored = f", {done}/{total} houses scored" if total else ""
            print(f"\rsubmission {job_id}: {st['status']}{scored} {next(spin)} {time.monotonic() - t0:.0f} s",
                  end="", file=sys.stderr, flush=True)
        time.sleep(poll_s)


def leaderboard(server: str, track: str) -> list[dict]:
    return _request(urllib.request.Request(f"{server.rstrip('/')}/api/v1/leaderboard?track={track}"))
