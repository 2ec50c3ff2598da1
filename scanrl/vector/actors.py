"""A vectorised Scan-RL environment whose shards are Ray actors: collection beyond one machine.

Each shard is an in-process :class:`scanrl.vector.ScanVecEnv` inside a Ray actor that holds one
CPU and casts its rays on one thread, on whatever node of the cluster Ray puts it. The caller
sends every actor its actions, then joins their replies (one info dict per env, as
:class:`scanrl.vector.ShardedScanVecEnv`'s workers send them). Semantics are
:class:`scanrl.vector.ScanVecEnv`'s: env ``i`` is seeded with ``seed + i``, so the same seed gives the
same episodes whatever the actor count, and the same as in one process.

Ray is the optional ``ray`` extra. With ``ray_address`` the env joins that cluster; without, it
uses the Ray instance this process has started, or starts a local one with a CPU per actor.
Every node needs the package installed; the houses are built (or read from each node's target
store) where the actors run.
"""
from __future__ import annotations

from typing import Any

from gymnasium.vector import AutoresetMode

from groundwork.executor import default_workers
from scanrl.env import ScanEnv
from scanrl.vector.shards import ShardedVecEnv, build_shard, run_on_shard, shard_sizes


class _Shard:
    """A Ray actor's state: one shard, built on the node the actor runs on."""

    def __init__(self, num_envs: int, autoreset_mode: AutoresetMode, env_kwargs: dict[str, Any]):
        self.venv = build_shard(num_envs, autoreset_mode, env_kwargs)

    def run(self, cmd: str, args: tuple):
        return run_on_shard(self.venv, cmd, args)


def _ray():
    try:
        # ray: an optional extra (pip install '.[ray]'), loaded only for collection on Ray
        import ray
    except ImportError:
        raise ImportError("collection on Ray needs Ray, an optional dependency: pip install 'houses3k[ray]' "
                          "(or pip install ray)") from None
    return ray


class RayScanVecEnv(ShardedVecEnv):
    """``num_envs`` Scan-RL envs split over ``actors`` Ray actors (default: one per core of
    this machine, at most one per env). Keyword arguments are :class:`scanrl.env.ScanEnv`'s and
    must pickle (house ids, a config; not a shared target cache)."""

    def __init__(self, num_envs: int, actors: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, ray_address: str | None = None,
                 **env_kwargs: Any):
        if "target_cache" in env_kwargs:
            raise ValueError("target_cache cannot be shared with Ray actors; each shard keeps its own")
        ray = _ray()
        sizes = shard_sizes(num_envs, actors or default_workers())
        # bad arguments fail here, in the caller's process, before any actor starts: an env
        # builds nothing until its first reset
        probe = ScanEnv(**env_kwargs)
        mode = self._set_shape(num_envs, sizes, autoreset_mode, probe.observation_space, probe.action_space)
        if not ray.is_initialized():
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if ray_address:
                kw["address"] = ray_address
            else:
                kw["num_cpus"] = len(sizes)   # a local instance: a CPU per actor
            ray.init(**kw)
        self._ray = ray
        actor = ray.remote(num_cpus=1, max_restarts=0)(_Shard)
        self._actors = [actor.remote(size, mode, env_kwargs) for size in sizes]
        self._closed = False

    def _call(self, cmd: str, args: list[tuple]) -> list:
        ray = self._ray
        refs = [a.run.remote(cmd, args[i]) for i, a in enumerate(self._actors)]
        replies, first = [], None
        for i, ref in enumerate(refs):   # every reply read before an error is raised
            try:
                replies.append(ray.get(ref))
            except ray.exceptions.RayActorError as exc:
                first = first or RuntimeError(f"Scan-RL Ray actor {i} died: {exc}")
            except ray.exceptions.RayTaskError as exc:   # the shard's own error (a NaN action: ValueError)
                cause = exc.as_instanceof_cause()
                cause.add_note(f"raised in Scan-RL Ray actor {i}")
                first = first or cause
        if first is not None:
            raise first
        return replies

    def close_extras(self, **kwargs) -> None:
        if getattr(self, "_closed", True):
            return
        self._closed = True
        for a in self._actors:
            self._ray.kill(a)
