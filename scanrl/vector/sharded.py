"""A vectorised Scan-RL environment whose envs are split over processes.

The envs are split into shards, one per process, each an in-process
:class:`scanrl.vector.ScanVecEnv` (so a shard still renders its envs in one batched call)
casting its rays on one thread. The caller's own process steps one shard while worker processes
step the others. In one process the Python parts of a step (poses, observation stacking, info)
hold the GIL and keep a 2-core machine from reaching twice the single-env rate. With a worker
for every shard the caller sat idle while they stepped; stepping a shard itself gives the
same speed (measured on 2 cores) with one process, and one copy of the houses, fewer. Actions
go out and results come back over pipes.

Semantics are those of :class:`scanrl.vector.ScanVecEnv` (next-step or same-step autoreset;
env ``i`` is seeded with ``seed + i``), so the same seed gives the same episodes whatever the shard count.
"""
from __future__ import annotations

import multiprocessing as mp
import traceback
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from groundwork.executor import default_workers
from scanrl.vector.inprocess import ScanVecEnv, autoreset_mode_of, vector_infos


def _shard_worker(conn, num_envs: int, autoreset_mode: AutoresetMode, env_kwargs: dict[str, Any]) -> None:
    try:
        venv = ScanVecEnv(num_envs, threads=1, render_threads=1, autoreset_mode=autoreset_mode, **env_kwargs)
    except BaseException as exc:   # report a bad env argument to the parent, not to a log nobody reads
        conn.send(("error", exc, traceback.format_exc()))
        conn.close()
        return
    conn.send(("ready", None, None))
    while True:
        try:
            cmd, args = conn.recv()
        except EOFError:           # the parent went away
            break
        if cmd == "close":
            break
        try:
            if cmd == "reset":
                out = venv.reset_envs(seed=args[0], options=args[1])
            elif cmd == "step":
                out = venv.step_envs(args)
            else:
                raise ValueError(f"unknown command {cmd!r}")
            conn.send(("ok", out, None))
        except BaseException as exc:
            conn.send(("error", exc, traceback.format_exc()))
    venv.close()
    conn.close()


class ShardedScanVecEnv(VectorEnv):
    """``num_envs`` Scan-RL envs split over ``processes`` processes, the caller's included
    (default: one per core, at most one per env; 1 steps them all here). Keyword arguments
    are :class:`scanrl.env.ScanEnv`'s and must pickle (house ids, a config; not a shared
    target cache)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, processes: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **env_kwargs: Any):
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        if "target_cache" in env_kwargs:
            raise ValueError("target_cache cannot be shared across processes; each shard keeps its own")
        mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {"autoreset_mode": mode}
        k = max(1, min(num_envs, processes or default_workers()))
        sizes = [num_envs // k + (1 if i < num_envs % k else 0) for i in range(k)]
        # the last shard, the smallest, is stepped here: this process also gathers the others'
        # results. Bad arguments fail here, in the caller's process, before any worker starts.
        self._local = ScanVecEnv(sizes[-1], threads=1, render_threads=1, autoreset_mode=mode, **env_kwargs)
        self.single_observation_space = self._local.single_observation_space
        self.single_action_space = self._local.single_action_space
        self.num_envs = num_envs
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._sizes = sizes
        self._bounds = np.cumsum([0] + sizes)
        ctx = mp.get_context("spawn")   # open3d and numba state do not survive a fork safely
        self._conns, self._procs = [], []
        self._closed = False
        for i, size in enumerate(sizes[:-1]):
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_shard_worker, args=(child, size, mode, env_kwargs), daemon=True,
                            name=f"scanrl-shard-{i}")
            p.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(p)
        self._gather(lambda: None)

    def _gather(self, local_call):
        """Run ``local_call`` (this process's shard) while the workers run theirs; then every
        worker's reply, all read before any error is raised so that no reply is left for the
        next call to mistake for its own."""
        local_exc = None
        try:
            local = local_call()
        except BaseException as exc:
            local, local_exc = None, exc
        replies = []
        for i, conn in enumerate(self._conns):
            try:
                replies.append(conn.recv())
            except (EOFError, ConnectionResetError) as exc:
                code = self._procs[i].exitcode
                self.close()
                raise RuntimeError(f"Scan-RL shard worker {i} died (exit code {code})") from exc
        if local_exc is not None:
            raise local_exc
        for i, (status, out, tb) in enumerate(replies):
            if status == "error":   # the worker's own exception (a NaN action stays a ValueError)
                out.add_note(f"raised in Scan-RL shard worker {i}:\n{tb}")
                raise out
        return [out for _, out, _ in replies] + [local]

    def _shard(self, values, i: int):
        return values[self._bounds[i]:self._bounds[i + 1]]

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        obs, infos = self.reset_envs(seed=seed, options=options)
        return obs, vector_infos(self, infos)

    def reset_envs(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """:meth:`reset` with one info dict per env (:meth:`ScanVecEnv.reset_envs`)."""
        n = self.num_envs
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i for i in range(n)]
        for i, conn in enumerate(self._conns):
            conn.send(("reset", (list(self._shard(seeds, i)), options)))
        outs = self._gather(lambda: self._local.reset_envs(seed=list(self._shard(seeds, len(self._conns))),
                                                           options=options))
        return np.concatenate([o for o, _ in outs]), [info for _, infos in outs for info in infos]

    def step(self, actions):
        obs, rewards, term, trunc, infos, finals = self.step_envs(actions)
        return obs, rewards, term, trunc, vector_infos(self, infos, finals)

    def step_envs(self, actions):
        """:meth:`step` with one info dict per env and the ends apart
        (:meth:`ScanVecEnv.step_envs`): the shards' replies as they came, joined."""
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"expected {self.num_envs} actions, got {len(actions)}")
        for i, conn in enumerate(self._conns):
            conn.send(("step", self._shard(actions, i)))
        outs = self._gather(lambda: self._local.step_envs(self._shard(actions, len(self._conns))))
        obs, rew, term, trunc = (np.concatenate([o[j] for o in outs]) for j in range(4))
        finals = {int(self._bounds[k]) + i: end for k, o in enumerate(outs) for i, end in o[5].items()}
        return obs, rew, term, trunc, [info for o in outs for info in o[4]], finals

    def close_extras(self, **kwargs) -> None:
        if getattr(self, "_closed", True):
            return
        self._closed = True
        for conn in self._conns:
            try:
                conn.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for p in self._procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
        for conn in self._conns:
            conn.close()
        self._local.close()
