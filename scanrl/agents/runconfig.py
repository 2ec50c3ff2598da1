"""Training runs as typed configs: :class:`TrainConfig` (with a nested
:class:`scanrl.config.EnvConfig`), read from TOML files. The bundled setups live in
``scanrl/agents/configs/*.toml``, one file per experiment setup; ``scanrl train NAME`` takes a
bundled name or a path."""
from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from scanrl.config import EnvConfig, default_store_dir

#: The training algorithms: DQN and PPO for discrete actions, DDPG for continuous ones.
ALGOS = ("dqn", "ppo", "ddpg")
#: The feature extractors of :mod:`scanrl.agents.networks` (named here, so a config is checked
#: without loading torch).
EXTRACTORS = ("nature", "paper", "light")

CONFIG_DIR = Path(__file__).parent / "configs"


@dataclass
class TrainConfig:
    """One training run. Steps are env steps; rates per gradient step.

    The collection defaults (16 envs over all cores, a gradient step per 16 env steps, the light
    network) won ``benchmark study`` against the paper's DQN (1 env, ratio 1, Nature strides), DQN
    over 8 envs at 1/8 and PPO at equal wall time (README); the bundled paper configs set the
    paper's."""

    name: str = field(default="run", metadata={"help": "run name: outputs go to OUT/NAME"})
    algo: str = field(default="dqn",
                      metadata={"help": "dqn (discrete actions), ppo (discrete) or ddpg (continuous)"})
    house: str = field(default="BAT6_SETA_HOUSE44", metadata={"help": "house to scan (single-house runs)"})
    houses: tuple[str, ...] = field(
        default=(),
        metadata={"help": "houses drawn one per episode (multi-house runs); overrides house"})
    target_mesh: str = field(
        default="",
        metadata={"help": "a mesh to scan instead of a house ('bunny' = the bundled Stanford Bunny)"})
    data_dir: str = field(
        default="",
        metadata={"help": "a generated dataset to read houses from (default: build them in memory)"})
    target_store: str = field(
        default="auto",
        metadata={"help": "directory of built houses (auto: $SCANRL_CACHE/targets or ~/.cache/scanrl/targets; "
                          "none: build every house in memory)"})
    episodes: int = field(default=500, metadata={"help": "training episodes"})
    seed: int = field(default=0, metadata={"help": "seed of the agent, its exploration and the env"})
    extractor: str = field(
        default="light",
        metadata={"help": "feature extractor: nature (strided), paper (stride-1 + max-pooling) or light "
                          "(nature's strides, half the channels; the default, chosen by benchmark study)"})
    n_envs: int = field(
        default=16,
        metadata={"help": "envs collected from together (the paper's: 1)"})
    processes: int = field(
        default=0,
        metadata={"help": "processes the n_envs are sharded over, this one included (0: one per core)"})
    replay_ratio: float = field(
        default=1 / 16,
        metadata={"help": "DQN/DDPG: gradient steps per env step (the paper's: 1; below 1 trains every "
                          "round(1 / (ratio * n_envs)) collection steps)"})
    features_dim: int = field(default=256, metadata={"help": "width of the dense layer after the convolutions"})
    learning_rate: float = field(default=2.5e-4, metadata={"help": "DQN: Adam learning rate"})
    gamma: float = field(default=0.95, metadata={"help": "discount (DQN 0.95; the ddpg configs set 0.99)"})
    buffer_size: int = field(
        default=10_000,
        metadata={"help": "replay capacity in transitions (DQN 10,000; DDPG 20,000)"})
    batch_size: int = field(default=32, metadata={"help": "minibatch (32 single-house, 10 multi-house)"})
    learning_starts: int = field(default=100, metadata={"help": "env steps before the first gradient step"})
    tau: float = field(default=0.01, metadata={"help": "soft target update rate, every step (DQN 0.01; DDPG 0.001)"})
    double: bool = field(default=True, metadata={"help": "DQN: double-DQN targets"})
    loss: str = field(default="mse", metadata={"help": "DQN loss: mse (the paper's) or huber"})
    epsilon_start: float = field(default=1.0, metadata={"help": "DQN: initial exploration rate"})
    epsilon_decay: float = field(default=0.999, metadata={"help": "DQN: epsilon multiplied by this every step"})
    epsilon_min: float = field(default=0.05, metadata={"help": "DQN: exploration floor"})
    actor_lr: float = field(default=5e-6, metadata={"help": "DDPG: actor learning rate"})
    critic_lr: float = field(default=5e-5, metadata={"help": "DDPG: critic learning rate"})
    ou_theta: float = field(default=0.15, metadata={"help": "DDPG: OU mean reversion"})
    ou_sigma: float = field(default=1.0, metadata={"help": "DDPG: initial OU scale (in [-1, 1] action units)"})
    ou_sigma_min: float = field(default=0.1, metadata={"help": "DDPG: OU scale after annealing"})
    ou_anneal_steps: int = field(default=1000, metadata={"help": "DDPG: steps over which the OU scale anneals"})
    ppo_n_steps: int = field(default=128, metadata={"help": "PPO: env steps per env between updates"})
    ppo_epochs: int = field(default=4, metadata={"help": "PPO: passes over each rollout"})
    ppo_minibatch: int = field(default=256, metadata={"help": "PPO: minibatch in transitions"})
    ppo_learning_rate: float = field(default=2.5e-4, metadata={"help": "PPO: Adam learning rate"})
    ppo_clip: float = field(default=0.1, metadata={"help": "PPO: clip range of the policy ratio"})
    ppo_ent_coef: float = field(default=0.01, metadata={"help": "PPO: entropy bonus"})
    ppo_gae_lambda: float = field(default=0.95, metadata={"help": "PPO: GAE lambda"})
    checkpoint_every: int = field(
        default=25,
        metadata={"help": "episodes between checkpoints (model, replay, progress)"})
    keep_best: bool = field(
        default=True,
        metadata={"help": "at each checkpoint, run the greedy policy (50 steps) and keep the best one as best.zip"})
    eval_houses: int = field(
        default=1,
        metadata={"help": "houses of that greedy check (the first of houses; single-house runs: the house)"})
    torch_threads: int = field(default=0, metadata={"help": "torch CPU threads (0 = all cores)"})
    env: EnvConfig = field(default_factory=EnvConfig, metadata={"help": "the environment ([env] table)"})

    def validate(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"unknown algorithm algo = {self.algo!r} (known: {', '.join(ALGOS)})")
        if self.extractor not in EXTRACTORS:
            raise ValueError(f"unknown network extractor = {self.extractor!r} (known: {', '.join(EXTRACTORS)})")
        want = "continuous" if self.algo == "ddpg" else "discrete"
        if self.env.action_space != want:
            raise ValueError(f"{self.algo} needs env.action_space = {want!r}, got {self.env.action_space!r}")
        for name in ("episodes", "n_envs", "ppo_n_steps", "ppo_epochs", "ppo_minibatch", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.processes < 0:
            raise ValueError(f"processes must be >= 0 (0: one per core), got {self.processes}")
        if not self.replay_ratio > 0:
            raise ValueError(f"replay_ratio must be > 0 (gradient steps per env step), got {self.replay_ratio}")
        if self.target_mesh and self.processes != 1:
            raise ValueError("a target_mesh run steps its envs in one process: set processes = 1")
        self.env.validate()

    def store_dir(self) -> str | None:
        """The target store's directory, None for none."""
        if self.target_store == "none":
            return None
        if self.target_store == "auto":
            return str(default_store_dir())
        return self.target_store

    def train_schedule(self) -> tuple[int, int]:
        """DQN/DDPG: (collection steps between updates, gradient steps per update) that give
        ``replay_ratio`` gradient steps per env step with ``n_envs`` envs, rounded."""
        per_collection = self.replay_ratio * self.n_envs
        if per_collection >= 1:
            return 1, max(1, round(per_collection))
        return max(1, round(1 / per_collection)), 1


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
    kw: dict[str, Any] = {}
    for key, value in data.items():
        typ = hints[key]
        if dataclasses.is_dataclass(typ):
            if not isinstance(value, dict):
                raise ValueError(f"{where}: [{key}] must be a table")
            kw[key] = _build(typ, value, f"{where} [{key}]")
        elif typing.get_origin(typ) is tuple:
            if not isinstance(value, list):
                raise ValueError(f"{where}: {key} must be a list, got {value!r}")
            kw[key] = tuple(tuple(v) if isinstance(v, list) else v for v in value)   # pairs come back as lists
        elif typ is float and isinstance(value, int) and not isinstance(value, bool):
            kw[key] = float(value)
        else:
            base = (
                typing.get_args(typ)[0]
                if typing.get_origin(typ) in (typing.Union, getattr(__import__("types"), "UnionType", None))
                else typ
            )
            if isinstance(base, type) and not isinstance(value, base):
                raise ValueError(f"{where}: {key} must be {base.__name__}, got {value!r}")
            kw[key] = value
    return cls(**kw)


def env_config_from(data: dict[str, Any], where: str) -> EnvConfig:
    """An :class:`~scanrl.config.EnvConfig` from its fields as a dict (a TOML ``[env]`` table or a
    policy card's ``env``); errors name ``where`` and the key."""
    return _build(EnvConfig, data, where)


def bundled_configs() -> list[str]:
    return sorted(p.stem for p in CONFIG_DIR.glob("*.toml"))


def load_config(name_or_path: str | Path, **overrides: Any) -> TrainConfig:
    """A :class:`TrainConfig` from a TOML file or a bundled config name; keyword overrides
    replace top-level fields. Errors name the file and the key."""
    p = Path(name_or_path)
    if not p.exists():
        cand = CONFIG_DIR / f"{name_or_path}.toml"
        if not cand.exists():
            raise FileNotFoundError(
                f"{name_or_path}: no such config file or bundled config (bundled: {', '.join(bundled_configs())})"
            )
        p = cand
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not valid TOML: {exc}") from None
    data.setdefault("name", p.stem)
    cfg = _build(TrainConfig, data, str(p))
    cfg = dataclasses.replace(cfg, **{k: v for k, v in overrides.items() if v is not None})
    try:
        cfg.validate()
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return cfg


def config_to_toml(cfg: TrainConfig) -> str:
    """The config as TOML (what a run directory keeps next to its outputs)."""

    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (tuple, list)):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        if v is None:
            raise TypeError
        return repr(v)

    def table(obj: Any, prefix: str) -> list[str]:
        lines, subs = [], []
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                subs.append((f.name, v))
            elif v is not None:
                lines.append(f"{f.name} = {fmt(v)}")
        for name, v in subs:
            lines += ["", f"[{prefix}{name}]"] + table(v, f"{prefix}{name}.")
        return lines

    return "\n".join(table(cfg, "")) + "\n"
