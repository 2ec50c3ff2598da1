"""DDPG, the paper's continuous agent: its ``[ddpg]`` config section and its registration. The
stable-baselines3 side (:class:`PaperDDPG`, the annealed Ornstein-Uhlenbeck noise, the model
builder, the ONNX head) is in :mod:`scanrl.agents.ddpg.model`, imported when first used."""
from __future__ import annotations

from dataclasses import dataclass

from groundwork.options import option
from scanrl.agents.registry import Algorithm, register


@dataclass
class DDPGConfig:
    """The ``[ddpg]`` table of a training config. Noise scales in SB3's [-1, 1] action units."""

    actor_lr: float = option(5e-6, "actor learning rate")
    critic_lr: float = option(5e-5, "critic learning rate")
    ou_theta: float = option(0.15, "Ornstein-Uhlenbeck mean reversion")
    ou_sigma: float = option(1.0, "initial Ornstein-Uhlenbeck scale")
    ou_sigma_min: float = option(0.1, "Ornstein-Uhlenbeck scale after annealing")
    ou_anneal_steps: int = option(1000, "env steps over which the noise scale anneals")

    def validate(self) -> None:
        """Every value is usable (an anneal over 0 steps starts at the floor)."""


ALGORITHM = register(Algorithm(
    name="ddpg", action_space="continuous", section=DDPGConfig, implementation="scanrl.agents.ddpg.model",
    saved_key="actor_lr", off_policy=True,
    summary="DDPG with separate actor and critic rates and annealed OU noise (the paper's continuous agent)"))

_MODEL_NAMES = ("PaperDDPG", "AnnealedOUNoise", "VectorOUNoise", "annealed_ou_noise")


def __getattr__(name: str):
    # the torch side on first use: `from scanrl.agents.ddpg import PaperDDPG` keeps working
    if name in _MODEL_NAMES:
        from scanrl.agents.ddpg import model

        return getattr(model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
