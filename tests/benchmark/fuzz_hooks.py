"""Schemathesis hooks for the leaderboard fuzz (``SCHEMATHESIS_HOOKS=tests.benchmark.fuzz_hooks``).

schemathesis 4.32 makes a "pattern-violating" string by appending ``*`` (its ``violate_pattern``
says so: "naive"), without checking that the result breaks the pattern; a name pattern that admits
``*`` then turns a valid request into a "schema-violating request accepted" failure. Such a
failure is dropped here when the form as sent validates against the operation's schema (and the
summary counts it as dropped): the service is still held to every check on every other case.
"""
from __future__ import annotations

import jsonschema
import schemathesis
from schemathesis.core.failures import AcceptedNegativeData


def _form_schema(case) -> dict | None:
    body = (case.operation.definition.raw.get("requestBody") or {}).get("content", {})
    return (body.get("multipart/form-data") or {}).get("schema")


def form_is_valid(schema: dict, body) -> bool:
    """Whether a multipart ``body`` (a dict, its file part bytes) meets ``schema``."""
    if not isinstance(body, dict):
        return False
    data = getattr(body.get("file"), "data", body.get("file"))   # schemathesis wraps bytes as Binary
    if not isinstance(data, (bytes, str)) or not data:
        return False
    # the file part is bytes, which JSON schema cannot type: the rest of the form is what is checked
    fields = {k: v for k, v in body.items() if k != "file"}
    rest = {**schema, "properties": {k: v for k, v in schema.get("properties", {}).items() if k != "file"},
            "required": [r for r in schema.get("required", []) if r != "file"]}
    return jsonschema.Draft202012Validator(rest).is_valid(fields)


@schemathesis.hook
def filter_failure(context, failure, case, response) -> bool:
    schema = _form_schema(case)
    return not (isinstance(failure, AcceptedNegativeData) and schema is not None and form_is_valid(schema, case.body))
