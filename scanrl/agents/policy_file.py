"""Policies from files, behind one interface: ``act(obs) -> actions`` on a batch of
(N, frame_stack, 84, 84) uint8 observations, greedy.

- ``.onnx``: run by onnxruntime (what the leaderboard takes: no pickles, no code). Input: one
  uint8 tensor (N, C, H, W); output ``action``: int64 (N,) for the discrete space or float32
  (N, 3) for the continuous one (and optionally ``q_values`` or ``logits``, (N, A) float32).
- ``.zip``: a stable-baselines3 model saved by ``scanrl train``. Loading one unpickles it, which
  can run code: load only your own.

Every failure (missing, truncated or corrupt file, wrong shapes or types) is a
:class:`PolicyFileError` naming the file and the problem.
"""
from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groundwork.atomic import sha256_file
from groundwork.problems import PathProblem
from scanrl.agents import registry


class PolicyFileError(PathProblem):
    """A policy file that cannot be used: ``path`` and what is wrong with it."""


@dataclass
class PolicySpec:
    """``kind`` "discrete" (``n_actions``) or "continuous" (``action_dim``); observation shape (C, H, W)."""

    kind: str
    obs_shape: tuple[int, int, int]
    n_actions: int = 0
    action_dim: int = 0


class OnnxPolicy:
    """An ONNX policy run by onnxruntime on the CPU, one thread by default (evaluations run
    several in parallel)."""

    def __init__(self, path: str | Path, threads: int = 1):
        # onnxruntime: loaded only where an ONNX policy is run
        import onnxruntime as ort

        self.path = Path(path)
        if not self.path.is_file():
            raise PolicyFileError(path, "no such file")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(self.path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:   # onnxruntime raises its own exception types for bad graphs
            raise PolicyFileError(path, f"not a loadable ONNX model ({type(exc).__name__}: "
                                        f"{str(exc).splitlines()[0][:200]})") from None
        self.spec = onnx_io_spec(self.session, path)
        self.input_name = self.session.get_inputs()[0].name

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.ascontiguousarray(obs, dtype=np.uint8)
        if obs.ndim == 3:
            obs = obs[None]
        (action,) = self.session.run(["action"], {self.input_name: obs})
        if self.spec.kind == "continuous" and not np.all(np.isfinite(action)):
            raise PolicyFileError(self.path, "the policy returned a non-finite action")
        return action


def onnx_io_spec(session, path: str | Path) -> PolicySpec:
    """Check an onnxruntime session's inputs and outputs against the policy contract."""
    ins = session.get_inputs()
    if len(ins) != 1:
        raise PolicyFileError(path, f"expected exactly one input (the observation), found {len(ins)}")
    inp = ins[0]
    if inp.type != "tensor(uint8)":
        raise PolicyFileError(path, f"input {inp.name!r} must be uint8, found {inp.type}")
    shape = inp.shape
    if len(shape) != 4 or not all(isinstance(d, int) for d in shape[1:]):
        raise PolicyFileError(path, f"input {inp.name!r} must be (N, C, H, W) with fixed C, H, W, found {shape}")
    outs = {o.name: o for o in session.get_outputs()}
    if "action" not in outs:
        raise PolicyFileError(path, f"no output named 'action' (outputs: {', '.join(outs) or 'none'})")
    out = outs["action"]
    obs_shape = tuple(int(d) for d in shape[1:])
    if out.type == "tensor(int64)" and len(out.shape) == 1:
        scores = outs.get("q_values") or outs.get("logits")
        n = scores.shape[1] if scores is not None and isinstance(scores.shape[1], int) else 6
        return PolicySpec("discrete", obs_shape, n_actions=int(n))
    if out.type == "tensor(float)" and len(out.shape) == 2 and isinstance(out.shape[1], int):
        return PolicySpec("continuous", obs_shape, action_dim=int(out.shape[1]))
    raise PolicyFileError(path, f"output 'action' must be int64 (N,) or float32 (N, D), found {out.type} {out.shape}")


class SB3Policy:
    """A stable-baselines3 model saved by ``scanrl train`` (trusted files only)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise PolicyFileError(path, "no such file")
        try:
            with zipfile.ZipFile(self.path) as zf:
                names = zf.namelist()
                bad = zf.testzip()
                data_bytes = zf.read("data") if bad is None and "data" in names else b""
        except zipfile.BadZipFile as exc:
            raise PolicyFileError(path, f"not a stable-baselines3 model (bad zip: {exc})") from None
        if bad is not None or "data" not in names or "policy.pth" not in names:
            raise PolicyFileError(
                path, "not a stable-baselines3 model (no data/policy.pth entries, or a corrupt entry)"
            )

        data = json.loads(data_bytes)
        # each algorithm's own hyperparameter names it
        algo = registry.of_saved_model(data)
        if algo is None:
            raise PolicyFileError(path, f"a stable-baselines3 model of no known algorithm (known: "
                                        f"{', '.join(registry.names())})")
        self.algo = algo.name
        try:
            # torch and SB3: loaded only where an SB3 model is (ONNX policies and the leaderboard need neither)
            self.model = algo.module().MODEL_CLASS.load(self.path, device="cpu")
        except Exception as exc:
            raise PolicyFileError(path, f"could not load the model ({type(exc).__name__}: {exc})") from None
        osp = self.model.observation_space
        if len(osp.shape) != 3:
            raise PolicyFileError(path, f"observation must be (C, H, W), the model has {osp.shape}")
        asp = self.model.action_space
        if hasattr(asp, "n"):
            self.spec = PolicySpec("discrete", tuple(osp.shape), n_actions=int(asp.n))
        else:
            self.spec = PolicySpec("continuous", tuple(osp.shape), action_dim=int(asp.shape[0]))

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action)


def policy_digest(path: str | Path) -> str:
    """sha256 naming a policy: of the file for ONNX; of the weights (``policy.pth``) inside a
    stable-baselines3 zip, whose other entries carry save times and system details."""
    if Path(path).suffix == ".zip":
        with zipfile.ZipFile(path) as zf:
            return hashlib.sha256(zf.read("policy.pth")).hexdigest()
    return sha256_file(path)


def weights_digest(path: str | Path) -> str:
    """sha256 naming a policy by its weights alone: over the digest of each weight tensor (its
    dtype, shape and values), in sorted order, so that two exports of the same weights agree
    whatever names, node order, opset or producer the exporter wrote. ONNX: the initializers and
    the tensors of Constant nodes; a stable-baselines3 zip: the tensors of ``policy.pth``."""
    p = Path(path)
    if p.suffix == ".zip":
        import io

        import torch

        with zipfile.ZipFile(p) as zf:
            state = torch.load(io.BytesIO(zf.read("policy.pth")), map_location="cpu", weights_only=True)
        arrays = [t.detach().numpy() for t in state.values()]
    else:
        import onnx
        from onnx import numpy_helper

        try:
            model = onnx.load(str(p), load_external_data=False)
        except Exception as exc:   # onnx raises its own DecodeError types
            raise PolicyFileError(p, f"not an ONNX model ({type(exc).__name__})") from None
        tensors = list(model.graph.initializer)
        tensors += [a.t for n in model.graph.node if n.op_type == "Constant" for a in n.attribute if a.name == "value"]
        arrays = [numpy_helper.to_array(t) for t in tensors]
    each = sorted(hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + np.ascontiguousarray(a).tobytes()).hexdigest()
                  for a in arrays)
    return hashlib.sha256("".join(each).encode()).hexdigest()


def load_policy(path: str | Path):
    """An :class:`OnnxPolicy` or :class:`SB3Policy` by the file's extension."""
    p = Path(path)
    if p.suffix == ".onnx":
        return OnnxPolicy(p)
    if p.suffix == ".zip":
        return SB3Policy(p)
    raise PolicyFileError(path, "unknown policy format: expected .onnx or .zip (stable-baselines3)")


def check_compatible(policy, env) -> None:
    """Raise :class:`PolicyFileError` if ``policy`` cannot drive ``env``."""
    spec = policy.spec
    if tuple(spec.obs_shape) != tuple(env.observation_space.shape):
        raise PolicyFileError(
            policy.path,
            f"policy takes observations {spec.obs_shape}, the env gives {tuple(env.observation_space.shape)}",
        )
    if spec.kind == "discrete":
        if not hasattr(env.action_space, "n") or spec.n_actions != env.action_space.n:
            raise PolicyFileError(
                policy.path, f"discrete policy with {spec.n_actions} actions cannot drive the env's {env.action_space}"
            )
    elif hasattr(env.action_space, "n") or spec.action_dim != env.action_space.shape[0]:
        raise PolicyFileError(
            policy.path, f"continuous policy with {spec.action_dim}-d actions cannot drive the env's {env.action_space}"
        )
