"""PPO, the on-policy discrete agent GenNBV trained: its ``[ppo]`` config section and its
registration. The stable-baselines3 side is in :mod:`scanrl.agents.ppo.model`."""
from __future__ import annotations

from dataclasses import dataclass

from groundwork.options import option
from scanrl.agents.registry import Algorithm, register


@dataclass
class PPOConfig:
    """The ``[ppo]`` table of a training config (in flat configs of before: ``ppo_`` + the key)."""

    n_steps: int = option(128, "env steps per env between updates")
    epochs: int = option(4, "passes over each rollout")
    minibatch: int = option(256, "minibatch in transitions")
    learning_rate: float = option(2.5e-4, "Adam learning rate")
    clip: float = option(0.1, "clip range of the policy ratio")
    ent_coef: float = option(0.01, "entropy bonus")
    gae_lambda: float = option(0.95, "GAE lambda")

    def validate(self) -> None:
        for name in ("n_steps", "epochs", "minibatch"):
            if getattr(self, name) < 1:
                raise ValueError(f"[ppo] {name} must be >= 1, got {getattr(self, name)}")


ALGORITHM = register(Algorithm(
    name="ppo", action_space="discrete", section=PPOConfig, implementation="scanrl.agents.ppo.model",
    saved_key="n_epochs", off_policy=False, flat_prefix="ppo_",
    summary="PPO with a shared convolutional stack (as GenNBV trained)"))
