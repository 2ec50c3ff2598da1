"""``benchmark serve``: the leaderboard as an HTTP service (FastAPI on uvicorn, the ``[serve]`` extra).

- ``POST /api/v1/submissions`` (multipart ``file``, ``name``, ``track``; ``Authorization: Bearer
  TOKEN``) -> 202 ``{"id", "status": "queued"}``, the job committed first. 401 without a valid
  token; 413 over the size limit, counted while the upload streams (the part already received is
  deleted); 409 for a file already on that track; 422 for an unknown track or a bad name; 429
  over the token's submissions a day.
- ``GET /api/v1/submissions/{id}`` with the owner's token -> its status (404 for anyone else).
- ``GET /api/v1/leaderboard?track=T`` -> the rows, curves as JSON arrays.
- ``GET /`` the page, rendered from the database on each request; ``GET /healthz``.

The server never opens a submitted model: it stores the bytes and their sha256. ``runners``
job-runner processes (:mod:`benchmark.leaderboard.runner`) score the queue, each job in an
evaluation process under the limits; one that dies is started again.
"""
from __future__ import annotations

import hashlib
import multiprocessing
import os
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Literal

from fastapi import FastAPI, HTTPException, Query, Request
from fastapi import Path as PathParam
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import HTMLResponse, JSONResponse
from python_multipart.multipart import MultipartParser, parse_options_header
from starlette.exceptions import HTTPException as StarletteHTTPException

from benchmark.leaderboard import contract, jobs
from benchmark.leaderboard.cache import ResultsCache
from benchmark.leaderboard.html import render_page, render_track
from benchmark.leaderboard.ranking import api_rows
from benchmark.leaderboard.rate import RequestRate
from benchmark.leaderboard.submission import MAX_BYTES, declared_budget, name_problem
from benchmark.scoring.ceilings import CeilingError, load_ceilings
from benchmark.tracks import OPERATOR_TRACKS, TRACKS, operator_seed
from scanrl.sensors import check_sensor

FIELD_BYTES = 1024   # the name and track fields


class UploadTooLarge(Exception):
    pass


class FieldTooLarge(UploadTooLarge):
    """A form field (name, track) over FIELD_BYTES: a bad field, not a file over the limit."""


class _Form:
    """A streamed multipart body: small fields kept, the ``file`` part written to disk and hashed,
    stopped at ``max_bytes``."""

    def __init__(self, boundary: bytes, folder: Path, max_bytes: int):
        self.fields: dict[str, str] = {}
        self.max_bytes = max_bytes
        self.file_path: Path | None = None
        self.file_bytes = 0
        self.sha = hashlib.sha256()
        self._folder = folder
        self._header_field = b""
        self._headers: dict[bytes, bytes] = {}
        self._name: str | None = None
        self._buf = bytearray()
        self._fh = None
        self.parser = MultipartParser(boundary, {
            "on_part_begin": self._begin, "on_header_field": self._hfield, "on_header_value": self._hvalue,
            "on_headers_finished": self._headers_done, "on_part_data": self._data, "on_part_end": self._end})

    def _begin(self) -> None:
        self._headers, self._header_field, self._name = {}, b"", None
        self._buf = bytearray()

    def _hfield(self, data: bytes, start: int, end: int) -> None:
        self._header_field = data[start:end].lower()

    def _hvalue(self, data: bytes, start: int, end: int) -> None:
        self._headers[self._header_field] = self._headers.get(self._header_field, b"") + data[start:end]

    def _headers_done(self) -> None:
        _, opts = parse_options_header(self._headers.get(b"content-disposition", b""))
        self._name = opts.get(b"name", b"").decode(errors="replace")
        if self._name == "file":
            fd, tmp = tempfile.mkstemp(suffix=".part", dir=self._folder)
            self._fh = os.fdopen(fd, "wb")
            self.file_path = Path(tmp)

    def _data(self, data: bytes, start: int, end: int) -> None:
        chunk = data[start:end]
        if self._name == "file":
            self.file_bytes += len(chunk)
            if self.file_bytes > self.max_bytes:
                raise UploadTooLarge
            self.sha.update(chunk)
            self._fh.write(chunk)
        else:
            self._buf += chunk
            if len(self._buf) > FIELD_BYTES:
                raise FieldTooLarge(self._name)

    def _end(self) -> None:
        if self._name == "file":
            self._fh.close()
            self._fh = None
        elif self._name:
            self.fields[self._name] = self._buf.decode(errors="replace")

    def discard(self) -> None:
        if self._fh is not None:
            self._fh.close()
        if self.file_path is not None:
            self.file_path.unlink(missing_ok=True)


def _exit_with_parent(parent: int) -> None:
    """In the page's painter process: exit once the server that started it is gone. A pool's
    worker holds both ends of its own task pipe, so a server killed outright would leave it
    waiting for ever (the job runners check their parent the same way)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def _no_space() -> HTTPException:
    return HTTPException(503, "the service is out of disk space: nothing of this upload was kept; send it again "
                              "later", headers={"Retry-After": "60"})


def closed_why(track: str) -> str | None:
    """Why this service cannot score ``track`` now (no operator's seed, no ceilings), or None."""
    if track in OPERATOR_TRACKS:
        try:
            operator_seed(track)
        except ValueError:
            return f"the {track} track is closed on this service: its operator has set no {track} seed"
    try:
        load_ceilings(track)   # the ranking needs them
    except CeilingError as exc:
        return f"the {track} track cannot be scored on this service: {exc.problem}"
    return None


class Runners:
    """``n`` job-runner processes, started again when one dies, stopped with the server."""

    def __init__(self, n: int, args: list[str]):
        self.n, self.args = n, args
        self.procs: list[subprocess.Popen] = []
        self._stop = threading.Event()
        self._watch: threading.Thread | None = None

    def start(self) -> None:
        self.procs = [self._spawn() for _ in range(self.n)]
        self._watch = threading.Thread(target=self._supervise, daemon=True)
        self._watch.start()

    def _spawn(self) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-m", "benchmark.leaderboard.runner", *self.args,
                                 "--parent-pid", str(os.getpid())])

    def _supervise(self) -> None:
        while not self._stop.wait(1.0):
            for i, p in enumerate(self.procs):
                if p.poll() is not None:
                    self.procs[i] = self._spawn()

    def stop(self) -> None:
        self._stop.set()
        for p in self.procs:
            p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


class _Submissions:
    """What the routes share: the database (one sqlite3 connection per server thread, as
    connections are not shared across threads), the uploads' folder and the limits."""

    def __init__(self, db: Path, folder: Path, max_bytes: int, daily_limit: int, rate_per_minute: int):
        self.db, self.folder, self.max_bytes, self.daily_limit = db, folder, max_bytes, daily_limit
        self.rate = RequestRate(rate_per_minute)
        self._painter: ProcessPoolExecutor | None = None
        self._painter_lock = threading.Lock()
        self.cache = ResultsCache(background=self.painter)
        #: the tracks this service can score, as its schema lists them (the rest are refused with 422)
        self.tracks = tuple(t for t in TRACKS if closed_why(t) is None)
        #: the upload form's fields, as its schema lists them (any other is refused with 422)
        self.form_fields = frozenset(contract.upload_form(self.tracks)["properties"])
        self._local = threading.local()

    def painter(self) -> ProcessPoolExecutor:
        """The process that draws the page's figures again when a track gains a row."""
        with self._painter_lock:
            if self._painter is None:
                self._painter = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                                    initializer=_exit_with_parent, initargs=(os.getpid(),))
        return self._painter

    def close(self) -> None:
        if self._painter is not None:
            self._painter.shutdown(wait=True, cancel_futures=True)

    def con(self):
        if getattr(self._local, "con", None) is None:
            self._local.con = jobs.open_db(self.db)
        return self._local.con

    def owner(self, request: Request) -> str:
        """The name of the request's token; a 401 without a valid one."""
        auth = request.headers.get("authorization", "")
        token = auth[7:].strip() if auth.lower().startswith("bearer ") else ""
        name = jobs.token_owner(self.con(), token) if token else None
        if name is None:
            raise HTTPException(401, "a valid token is needed: Authorization: Bearer TOKEN",
                                headers={"WWW-Authenticate": "Bearer"})
        wait = self.rate.wait_s(name)
        if wait:
            raise HTTPException(429, f"{name} is over {self.rate.per_minute} requests a minute: try again in "
                                     f"{wait} s", headers={"Retry-After": str(wait)})
        return name

    async def read_form(self, request: Request) -> _Form:
        """The streamed multipart body, the file on disk; 413 over the size limit, 422 for a body
        that is not a multipart form (nothing of a refused upload is kept)."""
        ctype, opts = parse_options_header(request.headers.get("content-type", ""))
        if ctype != b"multipart/form-data" or b"boundary" not in opts:
            raise HTTPException(422, "send multipart/form-data with the fields file, name and track")
        form = _Form(opts[b"boundary"], self.folder, self.max_bytes)
        try:
            async for chunk in request.stream():
                form.parser.write(chunk)
            form.parser.finalize()
        except UploadTooLarge as exc:
            form.discard()
            await self._drain(request, form.file_bytes)
            if isinstance(exc, FieldTooLarge):
                raise HTTPException(422, f"the field {exc.args[0]!r} is over {FIELD_BYTES} bytes "
                                         "(a submission needs a name of 1-80 printable characters)") from None
            raise HTTPException(413, f"the upload is over the {self.max_bytes / 2**20:g} MiB limit") from None
        except OSError as exc:
            form.discard()
            if jobs.out_of_space(exc):
                raise _no_space() from None
            raise
        except Exception as exc:   # a malformed body: python-multipart raises its own errors
            form.discard()
            raise HTTPException(422, f"malformed multipart body ({type(exc).__name__})") from None
        return form

    async def _drain(self, request: Request, seen: int) -> None:
        # the rest of a body over the limit is read and dropped, so that the client, still
        # sending, gets the answer and not a reset
        try:
            async for chunk in request.stream():
                seen += len(chunk)
                if seen > 4 * self.max_bytes:
                    break
        except RuntimeError:   # the body was read to its end already
            pass

    def check(self, form: _Form) -> tuple[str, str, dict]:
        """The form's name, track and declared budget (with the sensor, if it names one); a 422 for
        a bad field or a track this service cannot score (refused now, not after the upload has
        waited in the queue)."""
        name, track = form.fields.get("name", ""), form.fields.get("track", "")
        unknown = sorted(set(form.fields) - self.form_fields)
        if unknown:
            problem = f"unknown field {unknown[0]!r} (the form's fields: {', '.join(sorted(self.form_fields))})"
        elif form.file_path is None or form.file_bytes == 0:
            problem = "no file: send the .onnx as the field 'file'"
        elif track not in self.tracks:
            problem = closed_why(track) if track in TRACKS else f"unknown track {track!r}"
            problem += f" (this service scores: {', '.join(self.tracks) or 'none'})"
        else:
            problem = name_problem(name)
        declared = {}
        if not problem:
            try:
                declared = declared_budget(*(form.fields.get(k) for k in ("env_steps", "train_wall_s", "hardware")))
                if "sensor" in form.fields:   # what it sees through; a file uploaded alone has no card to say
                    check_sensor(form.fields["sensor"])
                    declared["sensor"] = form.fields["sensor"]
            except ValueError as exc:
                problem = str(exc)
        if problem:
            raise HTTPException(422, problem)
        why = closed_why(track)   # open when the service started, and closed since
        if why:
            raise HTTPException(503, why)
        return name, track, declared

    def queue(self, form: _Form, who: str, name: str, track: str, declared: dict) -> int:
        """The upload moved to its digest's name and its job committed; 429 over the token's
        submissions a day, 409 for a file already on the track."""
        c, sha = self.con(), form.sha.hexdigest()
        if jobs.recent_submissions(c, who) >= self.daily_limit:
            wait = max(1, int(jobs.submit_again_in(c, who, self.daily_limit)) + 1)
            raise HTTPException(429, f"{who} has made {self.daily_limit} submissions in the last 24 hours, "
                                     f"the limit: try again in {wait} s", headers={"Retry-After": str(wait)})
        dup = jobs.duplicate(c, sha, track)
        if dup:
            raise HTTPException(409, dup)
        final = self.folder / f"{sha}.onnx"
        os.replace(form.file_path, final)
        form.file_path = None
        try:
            return jobs.enqueue(c, name, track, sha, who, str(final), declared)
        except sqlite3.OperationalError as exc:
            final.unlink(missing_ok=True)   # no job, so no file: nothing of the refused upload is kept
            if jobs.out_of_space(exc):
                raise _no_space() from None
            raise


def create_app(db: str | Path, uploads: str | Path | None = None, max_bytes: int = MAX_BYTES,
               daily_limit: int = 10, runners: int = 0, runner_args: list[str] | None = None,
               rate_per_minute: int = 120) -> FastAPI:
    """The service over the leaderboard database ``db``; uploaded files are kept in ``uploads``
    (default: ``submissions/`` beside the database), ``runners`` job runners score them; a token
    may make ``rate_per_minute`` requests a minute (0: no limit) and ``daily_limit`` submissions a day."""
    db = Path(db)
    folder = Path(uploads) if uploads else db.parent / "submissions"
    folder.mkdir(parents=True, exist_ok=True)
    for part in folder.glob("*.part"):   # an upload a killed server was receiving: never queued
        part.unlink(missing_ok=True)
    jobs.open_db(db).close()
    pool = Runners(runners, ["--db", str(db), *(runner_args or [])]) if runners else None

    subs = _Submissions(db, folder, max_bytes, daily_limit, rate_per_minute)

    @asynccontextmanager
    async def lifespan(app):
        if pool:
            pool.start()
        yield
        if pool:
            pool.stop()
        subs.close()

    app = FastAPI(title="Houses3K next-best-view leaderboard", lifespan=lifespan)
    _add_routes(app, subs)
    _add_error_bodies(app)
    app.openapi = lambda: _openapi(app)
    return app


def _openapi(app: FastAPI) -> dict:
    """The schema FastAPI builds from the routes, with the bearer scheme the token routes name."""
    if app.openapi_schema is None:
        doc = get_openapi(title=app.title, version=app.version, routes=app.routes,
                          description="Submit a next-best-view policy (ONNX) and read the leaderboard.")
        doc.setdefault("components", {})["securitySchemes"] = contract.BEARER
        # FastAPI's own 422 body is replaced by the service's one error body (_add_error_bodies)
        for path in doc["paths"].values():
            for op in path.values():
                err = op.get("responses", {}).get("422")
                if err:
                    err["content"] = {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}
        for name in ("HTTPValidationError", "ValidationError"):
            doc["components"].get("schemas", {}).pop(name, None)
        app.openapi_schema = doc
    return app.openapi_schema


def _add_error_bodies(app: FastAPI) -> None:
    """Every refusal as ``{"error": "..."}``: the routes' own, a request the schema refuses, and
    Starlette's 404 and 405."""

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        return JSONResponse({"error": str(exc.detail)}, status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError):
        where = [f"{'.'.join(str(x) for x in e.get('loc', ()))}: {e.get('msg', '')}" for e in exc.errors()]
        return JSONResponse({"error": "; ".join(where) or "invalid request"}, status_code=422)


def _add_routes(app: FastAPI, subs: _Submissions) -> None:
    """The API, the page and the health check over ``subs``."""

    @app.post("/api/v1/submissions", **contract.submit_operation(subs.tracks))
    async def submit(request: Request):
        who = await run_in_threadpool(subs.owner, request)
        form = await subs.read_form(request)
        try:
            name, track, declared = subs.check(form)
            job_id = await run_in_threadpool(subs.queue, form, who, name, track, declared)
        finally:
            form.discard()
        return {"id": job_id, "status": "queued"}

    @app.get("/api/v1/submissions/{job_id}", **contract.status_operation())
    def status(request: Request, job_id: int = PathParam(ge=1, le=contract.MAX_ID)):
        who = subs.owner(request)
        job = jobs.get(subs.con(), job_id)
        if job is None or job["token_name"] != who:
            raise HTTPException(404, f"no submission {job_id} of yours")
        return {k: job[k] for k in ("id", "name", "track", "status", "reason", "houses_done", "houses_total")} \
            | {"row": job["row_id"]}

    @app.get("/api/v1/leaderboard", **contract.leaderboard_operation())
    def leaderboard(track: Literal[TRACKS] = Query(None, description="one track (default: all)")):
        return subs.cache.get(subs.con(), ("rows", track), api_rows, (subs.db, track), track)

    @app.get("/healthz", response_model=contract.Health, operation_id="health")
    def healthz():
        c = jobs.counts(subs.con())
        return {"ok": True, "queued": c["queued"], "running": c["running"]}

    @app.get("/", response_class=HTMLResponse, operation_id="page")
    def page():
        # a track's part is drawn again only when its own rows change
        board = "\n".join(subs.cache.get(subs.con(), ("page", t), render_track, (subs.db, t), t, dear=True)
                           for t in TRACKS)
        return HTMLResponse(render_page(subs.db, jobs.counts(subs.con()), board=board))


def serve(db: str | Path, host: str = "127.0.0.1", port: int = 8000, runners: int = 1,
          runner_args: list[str] | None = None, daily_limit: int = 10, max_bytes: int = MAX_BYTES,
          rate_per_minute: int = 120) -> None:
    # uvicorn: the [serve] extra
    import uvicorn

    app = create_app(db, runners=runners, runner_args=runner_args, daily_limit=daily_limit, max_bytes=max_bytes,
                     rate_per_minute=rate_per_minute)
    uvicorn.run(app, host=host, port=port, log_level="warning")
