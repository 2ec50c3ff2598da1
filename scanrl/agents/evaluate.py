"""Greedy evaluation of a policy file on the Scan-RL env (``scanrl eval``): one episode after
another (:func:`evaluate`), or many houses at once with the policy called on a batch
(:func:`evaluate_batched`)."""
from __future__ import annotations

from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from typing import Any, Callable

import numpy as np

from groundwork.executor import default_workers
from scanrl.agents.policy_file import check_compatible
from scanrl.baselines import EpisodeResult, run_episode
from scanrl.env import ScanEnv
from scanrl.limits import EVAL_STEPS


def policy_callable(policy, name: str = "scanrl"):
    """``(env, obs) -> action`` for :func:`scanrl.baselines.run_episode`; NaN actions and
    out-of-range discrete actions from the policy are errors, not silently clipped."""

    def act(env, obs):
        a = policy.act(obs[None])[0]
        if policy.spec.kind == "discrete":
            return int(a)
        return np.asarray(a, dtype=np.float32)

    act.__name__ = name
    return act


def evaluate(policy, env, episodes: int = 1, max_steps: int | None = EVAL_STEPS, houses: list[str] | None = None,
             seed: int = 0, name: str = "scanrl") -> list[EpisodeResult]:
    """Run ``episodes`` greedy episodes (seeds ``seed``..; house ``houses[i]`` if given)."""
    check_compatible(policy, env)
    fn = policy_callable(policy, name)
    out = []
    for i in range(episodes):
        house = houses[i % len(houses)] if houses else None
        out.append(run_episode(env, fn, max_steps=max_steps, seed=seed + i, house=house))
    return out


def evaluate_batched(policy, houses: list[str], n_envs: int = 8, max_steps: int | None = EVAL_STEPS, seed: int = 0,
                     name: str = "scanrl", finish: Callable[[ScanEnv, EpisodeResult], Any] | None = None,
                     threads: int | None = None, **env_kwargs: Any) -> list[tuple[EpisodeResult, Any]]:
    """One greedy episode of ``policy`` on each of ``houses``, ``n_envs`` at a time.

    Episode ``i`` scans ``houses[i]`` from seed ``seed + i``, as :func:`evaluate` and
    :func:`scanrl.baselines.run_episode` would, and gives the same episode: the envs are
    independent, and the policy is called once a round on the (k, C, H, W) batch of the k envs
    still scanning. The envs share their built targets (``env_kwargs`` are
    :class:`scanrl.env.ScanEnv`'s); their steps run in a thread pool of ``threads`` (default one
    per core). ``finish(env, result)``, if given, is called as each episode ends, before its
    env moves on (to read the reconstruction, say); returns (result, what ``finish`` returned)
    per house, in the order of ``houses``.
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, got {n_envs}")
    cache: OrderedDict = OrderedDict()
    envs = [ScanEnv(target_cache=cache, render_threads=1, **env_kwargs) for _ in range(min(n_envs, len(houses)))]
    if envs:
        check_compatible(policy, envs[0])
    batch = _Batch(envs, houses, max_steps, seed, name, finish)
    discrete = policy.spec.kind == "discrete"
    for k in range(len(envs)):   # resets in this thread: a house not built yet is built once
        batch.start(k)
    workers = threads or default_workers()
    with ThreadPoolExecutor(workers) if workers > 1 else nullcontext() as pool:
        while active := [k for k, st in enumerate(batch.state) if st is not None]:
            actions = policy.act(np.stack([batch.state[k][1] for k in active]))
            actions = [int(a) if discrete else np.asarray(a, dtype=np.float32) for a in actions]
            ended = (map(batch.step, active, actions) if pool is None or len(active) == 1
                     else pool.map(batch.step, active, actions))
            for k, done in zip(active, list(ended), strict=True):
                if done:
                    batch.start(k)
    return batch.out   # type: ignore[return-value]


class _Batch:
    """The envs of :func:`evaluate_batched` and where each stands: per env ``[house index, obs,
    distance, rewards, step limit]``, or None once the houses run out; ``out``: (result, what
    ``finish`` returned) per house."""

    def __init__(self, envs: list[ScanEnv], houses: list[str], max_steps: int | None, seed: int, name: str,
                 finish: Callable[[ScanEnv, EpisodeResult], Any] | None):
        self.envs, self.houses, self.max_steps, self.seed, self.name, self.finish = \
            envs, houses, max_steps, seed, name, finish
        self.out: list = [None] * len(houses)
        self.queue = iter(range(len(houses)))
        self.state: list[list | None] = [None] * len(envs)

    def _done(self, i: int, env: ScanEnv, res: EpisodeResult) -> None:
        self.out[i] = (res, self.finish(env, res) if self.finish else None)

    def start(self, k: int) -> None:
        """Env ``k`` on the next house (a zero-step limit: the episode is its first view)."""
        while (i := next(self.queue, None)) is not None:
            env = self.envs[k]
            obs, _ = env.reset(seed=self.seed + i, options={"house": self.houses[i]})
            self.state[k] = [i, obs, 0.0, [], env.cfg.max_steps if self.max_steps is None else self.max_steps]
            if self.state[k][4] > 0:
                return
            self._done(i, env, EpisodeResult.of(env, self.name, 0.0, [], False))
        self.state[k] = None

    def step(self, k: int, action) -> bool:
        """One step of env ``k``; whether its episode ended."""
        st = self.state[k]
        obs, r, terminated, truncated, info = self.envs[k].step(action)
        st[1] = obs
        st[2] += info["distance_moved"]
        st[3].append(r)
        if terminated or truncated or len(st[3]) >= st[4]:
            self._done(st[0], self.envs[k], EpisodeResult.of(self.envs[k], self.name, st[2], st[3], bool(terminated)))
            return True
        return False
