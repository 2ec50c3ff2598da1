"""The training algorithms, looked up by name.

Each algorithm is a package of :mod:`scanrl.agents` (``dqn/``, ``ppo/``, ``ddpg/``) whose
``__init__`` registers an :class:`Algorithm`: its name, the action space it drives, its config
section (a dataclass, the ``[NAME]`` table of a training config) and the module that holds the
torch side (the stable-baselines3 class, the model builder, the ONNX head). The record and the
section are light; the implementation module is imported only when a model is built, loaded or
exported, so a config is checked without loading torch.

An implementation module is an :class:`AlgorithmModule` (a test holds every registered one to
it): ``MODEL_CLASS``, ``build`` and ``onnx_head``; one whose checkpoints keep more than the model
file is also a :class:`CheckpointingModule`.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

#: The packages that register the built-in algorithms, imported on the first look-up.
BUILTIN = ("scanrl.agents.dqn", "scanrl.agents.ppo", "scanrl.agents.ddpg")

_REGISTRY: dict[str, Algorithm] = {}


@runtime_checkable
class AlgorithmModule(Protocol):
    """The contract of an algorithm's implementation module.

    ``MODEL_CLASS``: the stable-baselines3 class that trains and loads its models;
    ``build(cfg, venv, policy_kwargs, common_kwargs)``: a new model for a
    :class:`~scanrl.agents.runconfig.TrainConfig` (``common_kwargs``: what every algorithm is
    given, the discount, seed and device; an off-policy one adds ``cfg.off_policy``'s replay
    settings itself); ``onnx_head(model)``: ``(torch module, output names)``, the greedy policy
    as ONNX exports it."""

    MODEL_CLASS: type

    def build(self, cfg: Any, venv: Any, policy_kwargs: dict, common_kwargs: dict) -> Any: ...

    def onnx_head(self, model: Any) -> tuple[Any, list[str]]: ...


@runtime_checkable
class CheckpointingModule(AlgorithmModule, Protocol):
    """An :class:`AlgorithmModule` whose checkpoints keep state beside the model file (DDPG:
    how far its noise has annealed)."""

    def checkpoint_state(self, model: Any) -> dict: ...

    def restore_state(self, model: Any, state: dict) -> None: ...


@dataclass(frozen=True)
class Algorithm:
    """A training algorithm.

    ``name``: its key (``algo = "dqn"``, the ``[dqn]`` table); ``action_space``: "discrete" or
    "continuous", the env's that it drives; ``section``: its config dataclass; ``implementation``:
    the module path of its torch side (see the module doc); ``flat_prefix``: the prefix its
    section's keys had in the flat configs of before (``ppo_n_steps`` is ``[ppo] n_steps``);
    ``saved_key``: a hyperparameter that only this algorithm's saved models hold (how a model
    file names its algorithm); ``off_policy``: trains from a replay buffer; ``summary``: one line
    for help texts."""

    name: str
    action_space: str
    section: type
    implementation: str
    saved_key: str
    off_policy: bool
    summary: str
    flat_prefix: str = ""

    def module(self) -> AlgorithmModule:
        """The implementation module (imports torch and stable-baselines3)."""
        module: ModuleType = importlib.import_module(self.implementation)
        return module   # type: ignore[return-value]  (tests/scanrl/test_registry.py holds it to the contract)

    def flat_keys(self) -> dict[str, str]:
        """Flat config key -> field of this algorithm's section."""
        import dataclasses

        return {self.flat_prefix + f.name: f.name for f in dataclasses.fields(self.section)}


def register(algo: Algorithm) -> Algorithm:
    """Add ``algo`` to the registry (an algorithm's package calls this on import)."""
    if algo.action_space not in ("discrete", "continuous"):
        raise ValueError(f"algorithm {algo.name}: action_space must be 'discrete' or 'continuous', "
                         f"got {algo.action_space!r}")
    known = _REGISTRY.get(algo.name)
    if known is not None and known != algo:
        raise ValueError(f"algorithm {algo.name!r} is registered already (by {known.implementation})")
    _REGISTRY[algo.name] = algo
    return algo


def _load_builtins() -> None:
    for package in BUILTIN:
        importlib.import_module(package)


def algorithms() -> dict[str, Algorithm]:
    """Every registered algorithm by name, the built-in ones first."""
    _load_builtins()
    builtin = [p.rsplit(".", 1)[1] for p in BUILTIN]
    order = sorted(_REGISTRY, key=lambda n: builtin.index(n) if n in builtin else len(builtin))
    return {n: _REGISTRY[n] for n in order}


def names(action_space: str | None = None) -> tuple[str, ...]:
    """The algorithms' names (those that drive ``action_space``, if given)."""
    return tuple(n for n, a in algorithms().items() if action_space in (None, a.action_space))


def get(name: str) -> Algorithm:
    """The algorithm called ``name``; a ValueError lists the known ones."""
    found = algorithms().get(name)
    if found is None:
        raise ValueError(f"unknown algorithm {name!r} (known: {', '.join(names())})")
    return found


def of_saved_model(hyperparameters: dict) -> Algorithm | None:
    """The algorithm whose saved models hold these hyperparameters (a model file's ``data``),
    None if none does."""
    return next((a for a in algorithms().values() if a.saved_key in hyperparameters), None)


def of_model(model) -> Algorithm:
    """The algorithm of a live stable-baselines3 ``model``."""
    for a in algorithms().values():
        if isinstance(model, a.module().MODEL_CLASS):
            return a
    raise ValueError(f"{type(model).__name__} is the model of no registered algorithm (known: {', '.join(names())})")
