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

from gymnasium.vector import AutoresetMode

from groundwork.executor import default_workers
from scanrl.vector.shards import ShardedVecEnv, build_shard, run_on_shard, shard_sizes


def _shard_worker(conn, num_envs: int, autoreset_mode: AutoresetMode, env_kwargs: dict[str, Any]) -> None:
    try:
        venv = build_shard(num_envs, autoreset_mode, env_kwargs)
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
            conn.send(("ok", run_on_shard(venv, cmd, args), None))
        except BaseException as exc:
            conn.send(("error", exc, traceback.format_exc()))
    venv.close()
    conn.close()


class ShardedScanVecEnv(ShardedVecEnv):
    """``num_envs`` Scan-RL envs split over ``processes`` processes, the caller's included
    (default: one per core, at most one per env; 1 steps them all here). Keyword arguments
    are :class:`scanrl.env.ScanEnv`'s and must pickle (house ids, a config; not a shared
    target cache)."""

    def __init__(self, num_envs: int, processes: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **env_kwargs: Any):
        if "target_cache" in env_kwargs:
            raise ValueError("target_cache cannot be shared across processes; each shard keeps its own")
        sizes = shard_sizes(num_envs, processes or default_workers())
        # the last shard, the smallest, is stepped here: this process also gathers the others'
        # results. Bad arguments fail here, in the caller's process, before any worker starts.
        self._local = build_shard(sizes[-1], autoreset_mode, env_kwargs)
        mode = self._set_shape(num_envs, sizes, autoreset_mode, self._local.single_observation_space,
                               self._local.single_action_space)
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

    def _call(self, cmd: str, args: list[tuple]) -> list:
        for i, conn in enumerate(self._conns):
            conn.send((cmd, args[i]))
        return self._gather(lambda: run_on_shard(self._local, cmd, args[-1]))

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
