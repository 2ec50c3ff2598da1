"""Greedy evaluation of a policy file on the Scan-RL env (``scanrl eval``)."""
from __future__ import annotations

import numpy as np

from scanrl.agents.policy_file import check_compatible
from scanrl.baselines import EpisodeResult, run_episode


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


def evaluate(policy, env, episodes: int = 1, max_steps: int | None = 50, houses: list[str] | None = None,
             seed: int = 0, name: str = "scanrl") -> list[EpisodeResult]:
    """Run ``episodes`` greedy episodes (seeds ``seed``..; house ``houses[i]`` if given)."""
    check_compatible(policy, env)
    fn = policy_callable(policy, name)
    out = []
    for i in range(episodes):
        house = houses[i % len(houses)] if houses else None
        out.append(run_episode(env, fn, max_steps=max_steps, seed=seed + i, house=house))
    return out
