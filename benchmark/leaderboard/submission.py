"""Validating a leaderboard submission before anything runs it.

A submission is an ONNX file: one uint8 input (N, 6, 84, 84), an output ``action`` (int64 (N,)
for the discrete track env, float32 (N, 3) for the continuous one). Checked in this order, and
rejected at the first failure with a message naming the file: size limit, parse, the ONNX
checker, standard operators only (the default ONNX domain: no custom or contrib operators,
no external data), then the input and output shapes and types as onnxruntime sees them.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groundwork.atomic import sha256_file
from scanrl.agents.policy_file import OnnxPolicy, PolicyFileError

MAX_BYTES = 64 * 1024 * 1024
OBS_SHAPE = (6, 84, 84)
STANDARD_DOMAINS = ("", "ai.onnx")
#: exit codes of the evaluation process (:mod:`benchmark.leaderboard.worker`) for a refused file
#: and for one that ran out of its memory limit
EXIT_REFUSED, EXIT_OUT_OF_MEMORY = 3, 4
#: what onnxruntime's errors say when an allocation is refused (an address-space limit, say)
ALLOCATION_FAILURES = ("bad_alloc", "bfc_arena", "Failed to allocate", "MemoryError")


class SubmissionError(ValueError):
    """A rejected submission: the file and why."""

    def __init__(self, path: str | Path, problem: str):
        self.path, self.problem = str(path), problem
        super().__init__(f"rejected {path}: {problem}")


@dataclass(frozen=True)
class Submission:
    path: Path
    sha256: str
    size: int
    kind: str   # "discrete" or "continuous"


def check_size(path: Path, max_bytes: int = MAX_BYTES) -> int:
    """The file's size in bytes; a :class:`SubmissionError` if it is missing or over ``max_bytes``."""
    if not path.is_file():
        raise SubmissionError(path, "no such file")
    size = path.stat().st_size
    if size > max_bytes:
        raise SubmissionError(path, f"file is {size / 2**20:.1f} MiB, over the {max_bytes / 2**20:.0f} MiB limit")
    return size


#: A submission's name and a declared hardware, as the service's OpenAPI schema states them
#: (:mod:`benchmark.leaderboard.contract`): printable ASCII, so that what the schema admits and what
#: the check admits are one set (a JSON-schema pattern cannot say Python's ``isprintable``).
NAME_PATTERN = r"[\x20-\x7e]{1,80}"
HARDWARE_PATTERN = r"\x20*[\x21-\x7e][\x20-\x7e]*"
HARDWARE_MAX = 120
#: the largest declared budget: env steps, and wall seconds (about 30 years)
MAX_ENV_STEPS = 10**12
MAX_TRAIN_WALL_S = 1e9
# the JSON grammar of a whole number and of a number, as a form field carries them
_WHOLE = re.compile(r"[0-9]+")
_NUMBER = re.compile(r"-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?")


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a submission, or None."""
    if not isinstance(name, str) or not re.fullmatch(NAME_PATTERN, name):
        return "a submission needs a name of 1-80 printable ASCII characters"
    return None


def declared_budget(env_steps=None, train_wall_s=None, hardware=None) -> dict:
    """The training budget a submission declares, checked: ``env_steps`` a whole number in
    [0, MAX_ENV_STEPS], ``train_wall_s`` seconds in [0, MAX_TRAIN_WALL_S] (JSON's number grammar),
    ``hardware`` 1-120 printable ASCII characters, not all spaces (the spaces around it dropped);
    a value not given (None) is left out, an empty one refused. A ValueError names the field and
    what is wrong."""
    out: dict = {}
    if env_steps is not None:
        text = str(env_steps)
        if text.startswith("-") and _WHOLE.fullmatch(text[1:]):
            raise ValueError(f"env_steps must be >= 0, got {text}")
        if not _WHOLE.fullmatch(text):
            raise ValueError(f"env_steps must be a whole number of env steps, got {env_steps!r}")
        if int(text) > MAX_ENV_STEPS:
            raise ValueError(f"env_steps must be at most {MAX_ENV_STEPS}, got {text}")
        out["env_steps"] = int(text)
    if train_wall_s is not None:
        text = str(train_wall_s)
        wall = float(text) if _NUMBER.fullmatch(text) else float("nan")
        if not 0 <= wall <= MAX_TRAIN_WALL_S:
            raise ValueError(f"train_wall_s must be a finite number of seconds in [0, {MAX_TRAIN_WALL_S:g}], "
                             f"got {train_wall_s!r}")
        out["train_wall_s"] = wall
    if hardware is not None:
        text = str(hardware)
        if len(text) > HARDWARE_MAX or not re.fullmatch(HARDWARE_PATTERN, text):
            raise ValueError(f"hardware must be 1-{HARDWARE_MAX} printable ASCII characters "
                             "(e.g. '1x A100, 16 CPU cores')")
        out["hardware"] = text.strip(" ")
    return out


def budget_from_card(card: dict | None) -> dict:
    """The training budget a policy card states (:mod:`scanrl.agents.policy_card`): its
    ``training`` section's (or its top level's) env steps and wall seconds, and its machine."""
    if not card:
        return {}
    t = card.get("training") or card
    machine = card.get("machine") or {}
    hardware = ", ".join(str(x) for x in (machine.get("cpu"), f"{machine['cores']} cores" if machine.get("cores")
                                          else None, machine.get("gpu")) if x) or None
    return declared_budget(t.get("env_steps"), t.get("wall_s"), hardware)


def validate(path: str | Path, max_bytes: int = MAX_BYTES) -> Submission:
    # onnx: loaded only where a policy file is exported or checked
    import onnx
    from google.protobuf.message import DecodeError

    p = Path(path)
    size = check_size(p, max_bytes)
    if size == 0:
        raise SubmissionError(p, "file is empty")
    try:
        model = onnx.load(str(p), load_external_data=False)
    except (DecodeError, ValueError, RuntimeError) as exc:
        raise SubmissionError(p, f"not an ONNX model (truncated or corrupt: {type(exc).__name__})") from None
    if len(model.graph.node) == 0:
        raise SubmissionError(p, "not an ONNX model (no graph: truncated or corrupt)")
    try:
        onnx.checker.check_model(model, full_check=True)
    except Exception as exc:   # onnx raises ValidationError and shape-inference errors
        raise SubmissionError(p, f"fails the ONNX checker: {str(exc).splitlines()[0][:200]}") from None
    for imp in model.opset_import:
        if imp.domain not in STANDARD_DOMAINS:
            raise SubmissionError(p, f"imports the non-standard operator set {imp.domain!r}: only standard ONNX "
                                     "operators are accepted")
    for node in model.graph.node:
        if node.domain not in STANDARD_DOMAINS:
            raise SubmissionError(p, f"uses the custom operator {node.domain}::{node.op_type} (node {node.name!r}): "
                                     "only standard ONNX operators are accepted")
    if model.functions:
        raise SubmissionError(p, "defines local functions: only standard ONNX operators are accepted")
    for init in model.graph.initializer:
        if init.data_location == onnx.TensorProto.EXTERNAL:
            raise SubmissionError(p, f"tensor {init.name!r} refers to external data: submit one self-contained file")
    try:
        policy = OnnxPolicy(p)
    except PolicyFileError as exc:
        raise SubmissionError(p, exc.problem) from None
    if tuple(policy.spec.obs_shape) != OBS_SHAPE:
        raise SubmissionError(p, f"input must be uint8 (N, {', '.join(map(str, OBS_SHAPE))}), "
                                 f"found (N, {', '.join(map(str, policy.spec.obs_shape))})")
    if policy.spec.kind == "continuous" and policy.spec.action_dim != 3:
        raise SubmissionError(p, f"continuous output 'action' must be (N, 3), found (N, {policy.spec.action_dim})")

    try:   # one forward pass on a batch of two: shapes declared are shapes produced
        out = policy.act(np.zeros((2, *OBS_SHAPE), np.uint8))
    except Exception as exc:
        if any(m in str(exc) for m in ALLOCATION_FAILURES):   # onnxruntime's own error for a refused allocation
            raise MemoryError(f"{p}: the test forward pass could not allocate its memory") from None
        raise SubmissionError(p, f"fails on a test observation: {type(exc).__name__}: {str(exc)[:200]}") from None
    want = (2,) if policy.spec.kind == "discrete" else (2, 3)
    if tuple(out.shape) != want:
        raise SubmissionError(p, f"output 'action' has shape {tuple(out.shape)} for a batch of 2, expected {want}")
    return Submission(p, sha256_file(p), size, policy.spec.kind)
