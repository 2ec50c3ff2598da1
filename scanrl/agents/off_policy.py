"""The replay settings that the off-policy algorithms (DQN, DDPG) share: the ``[off_policy]``
table of a training config, and the keyword arguments they give stable-baselines3's
``OffPolicyAlgorithm``. An on-policy algorithm (PPO) is never handed them."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from groundwork.options import option


@dataclass
class OffPolicyConfig:
    """The ``[off_policy]`` table of a training config: the replay buffer and the update rate.
    Steps are env steps, over all the run's envs."""

    replay_ratio: float = option(
        1 / 16, "gradient steps per env step (the paper's: 1; below 1 trains every "
                "round(1 / (ratio * n_envs)) collection steps)")
    buffer_size: int = option(10_000, "replay capacity in transitions (DQN 10,000; DDPG 20,000)")
    batch_size: int = option(32, "minibatch (32 single-house, 10 multi-house)")
    learning_starts: int = option(100, "env steps before the first gradient step")
    tau: float = option(0.01, "soft target update rate, every step (DQN 0.01; DDPG 0.001)")

    def validate(self) -> None:
        for name in ("buffer_size", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"[off_policy] {name} must be >= 1, got {getattr(self, name)}")
        if not self.replay_ratio > 0:
            raise ValueError(f"[off_policy] replay_ratio must be > 0 (gradient steps per env step), "
                             f"got {self.replay_ratio}")
        if self.learning_starts < 0:
            raise ValueError(f"[off_policy] learning_starts must be >= 0, got {self.learning_starts}")
        if not 0 < self.tau <= 1:
            raise ValueError(f"[off_policy] tau must be in (0, 1], got {self.tau}")

    def train_schedule(self, n_envs: int) -> tuple[int, int]:
        """(collection steps between updates, gradient steps per update) that give
        ``replay_ratio`` gradient steps per env step with ``n_envs`` envs, rounded."""
        per_collection = self.replay_ratio * n_envs
        if per_collection >= 1:
            return 1, max(1, round(per_collection))
        return max(1, round(1 / per_collection)), 1

    def algorithm_kwargs(self, n_envs: int) -> dict[str, Any]:
        """What stable-baselines3's ``OffPolicyAlgorithm`` takes of these settings."""
        every, grad_steps = self.train_schedule(n_envs)
        return dict(buffer_size=self.buffer_size, batch_size=self.batch_size, learning_starts=self.learning_starts,
                    tau=self.tau, train_freq=(every, "step"), gradient_steps=grad_steps,
                    # observations stored once (next = the following slot): half the replay's memory
                    optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False})
