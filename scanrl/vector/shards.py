"""What every Scan-RL vector env split into shards shares: the shard sizes, the spaces, and
reset and step joined from the shards' replies, whoever runs the shards (worker processes,
:class:`scanrl.vector.ShardedScanVecEnv`; Ray actors, :class:`scanrl.vector.RayScanVecEnv`).

A shard is an in-process :class:`scanrl.vector.ScanVecEnv`; it answers ``reset_envs`` and
``step_envs`` with one info dict per env, and the joined env batches them once. Env ``i`` is
seeded with ``seed + i`` whatever the shards, so the same seed gives the same episodes for any
shard count, and the same as in one process.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from scanrl.vector.inprocess import ScanVecEnv, autoreset_mode_of, vector_infos


def shard_sizes(num_envs: int, shards: int) -> list[int]:
    """``num_envs`` split into ``shards`` (at most one per env) as evenly as they go, larger first."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be at least 1, got {num_envs}")
    k = max(1, min(num_envs, shards))
    return [num_envs // k + (1 if i < num_envs % k else 0) for i in range(k)]


def build_shard(num_envs: int, autoreset_mode: AutoresetMode | str, env_kwargs: dict[str, Any]) -> ScanVecEnv:
    """A shard: ``num_envs`` envs stepped one after another, their ray casts on one thread (the
    process or actor that holds it has one core for it)."""
    return ScanVecEnv(num_envs, threads=1, render_threads=1, autoreset_mode=autoreset_mode, **env_kwargs)


def run_on_shard(venv: ScanVecEnv, cmd: str, args: tuple):
    """What a shard does with a command of :meth:`ShardedVecEnv._call`."""
    if cmd == "reset_envs":
        return venv.reset_envs(seed=args[0], options=args[1])
    if cmd == "step_envs":
        return venv.step_envs(args[0])
    raise ValueError(f"unknown shard command {cmd!r}")


class ShardedVecEnv(VectorEnv):
    """The contract of a sharded vector env: a subclass sets up its shards and implements
    :meth:`_call` (one command to every shard, the replies in shard order)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def _set_shape(self, num_envs: int, sizes: list[int], autoreset_mode: AutoresetMode | str,
                   single_observation_space, single_action_space) -> AutoresetMode:
        mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {"autoreset_mode": mode}
        self.num_envs = num_envs
        self.single_observation_space = single_observation_space
        self.single_action_space = single_action_space
        self.observation_space = batch_space(single_observation_space, num_envs)
        self.action_space = batch_space(single_action_space, num_envs)
        self._sizes = sizes
        self._bounds = np.cumsum([0] + sizes)
        return mode

    def _call(self, cmd: str, args: list[tuple]) -> list[Any]:
        """Run ``cmd`` (``reset_envs`` or ``step_envs``) on every shard, shard ``i`` with
        ``args[i]``; the replies in shard order, every one read before an error is raised."""
        raise NotImplementedError

    def _shard(self, values, i: int):
        return values[self._bounds[i]:self._bounds[i + 1]]

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        obs, infos = self.reset_envs(seed=seed, options=options)
        return obs, vector_infos(self, infos)

    def reset_envs(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """:meth:`reset` with one info dict per env (:meth:`ScanVecEnv.reset_envs`)."""
        n = self.num_envs
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i for i in range(n)]
        outs = self._call("reset_envs", [(list(self._shard(seeds, i)), options) for i in range(len(self._sizes))])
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
        outs = self._call("step_envs", [(self._shard(actions, i),) for i in range(len(self._sizes))])
        obs, rew, term, trunc = (np.concatenate([o[j] for o in outs]) for j in range(4))
        finals = {int(self._bounds[k]) + i: end for k, o in enumerate(outs) for i, end in o[5].items()}
        return obs, rew, term, trunc, [info for o in outs for info in o[4]], finals
