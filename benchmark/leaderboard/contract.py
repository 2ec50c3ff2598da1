"""The leaderboard service's contract: what each operation takes and answers, as its OpenAPI schema
states it (``GET /openapi.json``).

The routes of :mod:`benchmark.leaderboard.server` read the upload as a stream (to count its bytes
as they arrive), so FastAPI cannot infer its body: the multipart form is stated here, from the same
rules the server checks (:mod:`benchmark.leaderboard.submission`). Every error is one body,
``{"error": "..."}``, and every status an operation can answer is listed with it, so that a client
generated from the schema can submit and a fuzzer can hold the service to it.
"""
from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from benchmark.leaderboard.submission import (
    HARDWARE_MAX,
    HARDWARE_PATTERN,
    MAX_ENV_STEPS,
    MAX_TRAIN_WALL_S,
    NAME_PATTERN,
)
from scanrl.sensors import SENSORS

#: the largest id SQLite stores (a signed 64-bit integer)
MAX_ID = 2**63 - 1
JOB_STATUSES = ("queued", "running", "scored", "refused", "failed")


class Error(BaseModel):
    """Every refusal: one line saying what was wrong."""

    error: str


class Queued(BaseModel):
    id: int = Field(description="the submission's id, for GET /api/v1/submissions/{id}")
    status: Literal["queued"]


class SubmissionStatus(BaseModel):
    id: int
    name: str
    track: str
    status: Literal[JOB_STATUSES]
    reason: str | None = Field(description="why it was refused or failed")
    houses_done: int | None = Field(description="houses scored so far (while running)")
    houses_total: int | None
    row: int | None = Field(description="its leaderboard row, once scored")


class Health(BaseModel):
    ok: bool
    queued: int = Field(description="jobs waiting for a runner")
    running: int


def _errors(*codes: int, **why: str) -> dict[int, dict]:
    return {c: {"model": Error, "description": why.get(f"s{c}", _WHY[c])} for c in codes}


_WHY = {
    401: "no valid token (`Authorization: Bearer TOKEN`)",
    404: "no such submission of this token's",
    409: "this file is on that track already, under this protocol",
    413: "the file is over the service's upload limit (nothing of it is kept)",
    422: "a request that breaks this schema: a bad field, an unknown track, a body that is not the form",
    429: "over the token's submissions a day, or its requests a minute: see Retry-After",
    503: "the track cannot be scored on this service now, or the service is out of disk space (see Retry-After)",
}
_RETRY_AFTER = {"Retry-After": {"description": "seconds until the token may submit again",
                                "schema": {"type": "integer", "minimum": 1}}}
_WWW_AUTH = {"WWW-Authenticate": {"description": "Bearer", "schema": {"type": "string"}}}


def upload_form(tracks: tuple[str, ...]) -> dict[str, Any]:
    """The JSON schema of the submission form, for a service that scores ``tracks``."""
    return {
        "type": "object",
        "required": ["file", "name", "track"],
        "additionalProperties": False,
        "properties": {
            "file": {"type": "string", "format": "binary", "minLength": 1,
                     "description": "the policy, an .onnx file (the service stores it; a runner checks it)"},
            "name": {"type": "string", "pattern": f"^{NAME_PATTERN}$", "minLength": 1, "maxLength": 80,
                     "description": "the row's name: 1-80 printable ASCII characters"},
            "track": {"type": "string", "enum": list(tracks), "description": "the track it is scored on"},
            "env_steps": {"type": "integer", "minimum": 0, "maximum": MAX_ENV_STEPS,
                          "description": "declared: the env steps it was trained for"},
            "train_wall_s": {"type": "number", "minimum": 0, "maximum": MAX_TRAIN_WALL_S,
                             "description": "declared: its training wall time, seconds"},
            "hardware": {"type": "string", "pattern": f"^{HARDWARE_PATTERN}$", "minLength": 1,
                         "maxLength": HARDWARE_MAX, "description": "declared: what it was trained on"},
            "sensor": {"type": "string", "enum": list(SENSORS),
                       "description": "what the policy sees through (scanrl.sensors; default: gray)"},
        },
    }


BEARER = {"bearer": {"type": "http", "scheme": "bearer", "description": "a token from `benchmark token add`"}}


def submit_operation(tracks: tuple[str, ...]) -> dict[str, Any]:
    """The route arguments of ``POST /api/v1/submissions``."""
    responses = _errors(401, 409, 413, 422, 429, 503)
    responses[401]["headers"] = _WWW_AUTH
    responses[429]["headers"] = _RETRY_AFTER
    responses[503]["headers"] = {"Retry-After": {"description": "seconds to wait, where the disk is full",
                                                 "schema": {"type": "integer", "minimum": 1}}}
    return {
        "status_code": 202, "response_model": Queued, "operation_id": "submit", "responses": responses,
        "summary": "Submit a policy to be scored",
        "openapi_extra": {"security": [{"bearer": []}], "requestBody": {
            "required": True, "content": {"multipart/form-data": {"schema": upload_form(tracks)}}}},
    }


def status_operation() -> dict[str, Any]:
    """The route arguments of ``GET /api/v1/submissions/{job_id}``."""
    responses = _errors(401, 404, 422, 429)
    responses[401]["headers"] = _WWW_AUTH
    responses[429]["headers"] = _RETRY_AFTER
    return {"response_model": SubmissionStatus, "operation_id": "submission_status", "responses": responses,
            "summary": "A submission's status (its owner's token)", "openapi_extra": {"security": [{"bearer": []}]}}


def leaderboard_operation() -> dict[str, Any]:
    """The route arguments of ``GET /api/v1/leaderboard``."""
    return {"response_model": list[dict[str, Any]], "operation_id": "leaderboard", "responses": _errors(422),
            "summary": "The rows of a track (or of every track) in rank order"}
