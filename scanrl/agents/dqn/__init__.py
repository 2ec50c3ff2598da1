"""DQN, the paper's discrete agent: its ``[dqn]`` config section and its registration. The
stable-baselines3 side (:class:`DoubleDQN`, the model builder, the ONNX head) is in
:mod:`scanrl.agents.dqn.model`, imported when first used."""
from __future__ import annotations

from dataclasses import dataclass

from groundwork.options import option
from scanrl.agents.registry import Algorithm, register

LOSSES = ("mse", "huber")


@dataclass
class DQNConfig:
    """The ``[dqn]`` table of a training config. Rates per gradient step; epsilon per env step."""

    learning_rate: float = option(2.5e-4, "Adam learning rate")
    double: bool = option(True, "double-DQN targets")
    loss: str = option("mse", "TD loss: mse (the paper's) or huber")
    epsilon_start: float = option(1.0, "initial exploration rate")
    epsilon_decay: float = option(0.999, "epsilon multiplied by this every env step")
    epsilon_min: float = option(0.05, "exploration floor")

    def validate(self) -> None:
        if self.loss not in LOSSES:
            raise ValueError(f"[dqn] loss must be one of {', '.join(LOSSES)}, got {self.loss!r}")


ALGORITHM = register(Algorithm(
    name="dqn", action_space="discrete", section=DQNConfig, implementation="scanrl.agents.dqn.model",
    saved_key="exploration_initial_eps", off_policy=True,
    summary="double DQN with an exponential epsilon decay (the paper's discrete agent)"))

_MODEL_NAMES = ("DoubleDQN", "double_dqn_targets", "exponential_epsilon")


def __getattr__(name: str):
    # the torch side on first use: `from scanrl.agents.dqn import DoubleDQN` keeps working
    if name in _MODEL_NAMES:
        from scanrl.agents.dqn import model

        return getattr(model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
