"""Training runs as typed configs: :class:`TrainConfig` (with a nested
:class:`scanrl.config.EnvConfig`), read from TOML files. The bundled setups live in
``scanrl/agents/configs/*.toml``, one file per experiment setup; ``scanrl train NAME`` takes a
bundled name or a path."""
from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import tomllib

from groundwork.options import from_dict, option
from houses3k.model.ids import DEFAULT_HOUSE, SETS
from scanrl.agents import registry
from scanrl.agents.ddpg import DDPGConfig
from scanrl.agents.dqn import DQNConfig
from scanrl.agents.off_policy import OffPolicyConfig
from scanrl.agents.ppo import PPOConfig
from scanrl.config import EnvConfig, default_store_dir

#: The feature extractors of :mod:`scanrl.agents.networks` (named here, so a config is checked
#: without loading torch).
EXTRACTORS = ("nature", "paper", "light")

CONFIG_DIR = Path(str(resources.files("scanrl.agents") / "configs"))


def __getattr__(name: str):
    # ALGOS, read from the registry (an algorithm registered later is listed too)
    if name == "ALGOS":
        return registry.names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _flat_keys() -> dict[str, tuple[str, str]]:
    """A flat config key of before -> (its section, the key there): an algorithm's, or the
    replay settings' (``replay_ratio`` is ``[off_policy] replay_ratio``)."""
    out = {flat: (a.name, key) for a in registry.algorithms().values() for flat, key in a.flat_keys().items()}
    return {**out, **{f.name: ("off_policy", f.name) for f in dataclasses.fields(OffPolicyConfig)}}


#: where a run's envs step (``collector``): worker processes on this machine, or Ray actors
COLLECTORS = ("processes", "ray")


@dataclass(init=False)
class TrainConfig:
    """One training run: the part every algorithm shares, the replay settings of the off-policy
    algorithms (``off_policy``, the ``[off_policy]`` table: only DQN and DDPG read it), then one
    section per algorithm (``dqn``, ``ppo``, ``ddpg``: the ``[dqn]``, ``[ppo]``, ``[ddpg]`` tables
    of a TOML config), of which ``algo`` names the one in use, and the env (``[env]``). Steps are
    env steps; rates per gradient step.

    The collection defaults (16 envs over all cores, a gradient step per 16 env steps, the light
    network) won ``benchmark study`` against the paper's DQN (1 env, ratio 1, Nature strides), DQN
    over 8 envs at 1/8 and PPO at equal wall time (README); the bundled paper configs set the
    paper's.

    A section's keys given flat, as configs and callers wrote them before the sections
    (``TrainConfig(learning_rate=...)``, ``ppo_n_steps = 32`` or ``replay_ratio = 1.0`` in a TOML
    file), still set the section's field (``dqn.learning_rate``, ``ppo.n_steps``,
    ``off_policy.replay_ratio``), with a deprecation note; reading ``cfg.ppo_n_steps`` reads
    ``cfg.ppo.n_steps``."""

    name: str = option("run", "run name: outputs go to OUT/NAME")
    algo: str = option("dqn", "the algorithm: dqn (discrete actions), ppo (discrete) or ddpg (continuous)")
    house: str = option(DEFAULT_HOUSE, "house to scan (single-house runs)")
    houses: tuple[str, ...] = option((), "houses drawn one per episode (multi-house runs); overrides house")
    shapes: int = option(0, "shapes of houses3k.shapes (seed shapes_seed, indices 0..shapes-1) drawn beside the "
                            "houses (untextured targets that are not houses)")
    shapes_seed: int = option(0, "the shapes' seed (the plan results use seed 1, the outside track the operator's)")
    shape_share: float = option(0.5, "the share of episodes on a shape when both houses and shapes are given")
    shape_sets: str = option("", "texture sets (letters of ABCDE) each shape is also drawn painted with "
                                 "(SHAPE_..._SET<X>); empty: plain shapes only")
    target_mesh: str = option("", "a mesh to scan instead of a house ('bunny' = the bundled Stanford Bunny)")
    data_dir: str = option("", "a generated dataset to read houses from (default: build them in memory)")
    target_store: str = option(
        "auto", "directory of built houses (auto: $SCANRL_CACHE/targets or ~/.cache/scanrl/targets; "
                "none: build every house in memory)")
    episodes: int = option(500, "training episodes")
    seed: int = option(0, "seed of the agent, its exploration and the env")
    extractor: str = option(
        "light", "feature extractor: nature (strided), paper (stride-1 + max-pooling) or light "
                 "(nature's strides, half the channels; the default, chosen by benchmark study)")
    n_envs: int = option(16, "envs collected from together (the paper's: 1)")
    processes: int = option(0, "processes the n_envs are sharded over, this one included (0: one per core)")
    collector: str = option(
        "processes", "where the envs step: processes (on this machine) or ray (as many Ray actors as processes "
                     "would be, on the cluster at ray_address); the same episodes either way")
    ray_address: str = option("", "the Ray cluster of collector = ray (empty: this process's Ray, or a local one)")
    features_dim: int = option(256, "width of the dense layer after the convolutions")
    gamma: float = option(0.95, "discount (DQN 0.95; the ddpg configs set 0.99)")
    checkpoint_every: int = option(25, "episodes between checkpoints (model, replay, progress)")
    keep_best: bool = option(
        True, "at each checkpoint, run the greedy policy (EVAL_STEPS) and keep the best one as best.zip")
    eval_houses: int = option(1, "houses of that greedy check (the first of houses; single-house runs: the house)")
    torch_threads: int = option(0, "torch CPU threads (0 = all cores)")
    off_policy: OffPolicyConfig = option(
        factory=OffPolicyConfig, help="the replay settings DQN and DDPG share ([off_policy] table)")
    dqn: DQNConfig = option(factory=DQNConfig, help="DQN's settings ([dqn] table)")
    ppo: PPOConfig = option(factory=PPOConfig, help="PPO's settings ([ppo] table)")
    ddpg: DDPGConfig = option(factory=DDPGConfig, help="DDPG's settings ([ddpg] table)")
    env: EnvConfig = option(factory=EnvConfig, help="the environment ([env] table)")

    def __init__(self, **kwargs: Any) -> None:
        flat_map = _flat_keys()
        flat = {k: kwargs.pop(k) for k in list(kwargs) if k in flat_map}
        fields = dataclasses.fields(self)
        unknown = sorted(set(kwargs) - {f.name for f in fields})
        if unknown:
            raise TypeError(f"TrainConfig: unknown field(s) {', '.join(unknown)}")
        for f in fields:
            if f.name in kwargs:
                value = kwargs[f.name]
            else:
                value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            object.__setattr__(self, f.name, value)
        if flat:
            note_flat_keys(flat, "TrainConfig()")
        for key, value in flat.items():
            section, name = flat_map[key]
            setattr(self, section, dataclasses.replace(getattr(self, section), **{name: value}))

    def __getattr__(self, name: str) -> Any:
        # only reached for names that are not fields: a flat key of before reads its section
        flat = _flat_keys().get(name) if not name.startswith("__") else None
        if flat is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(getattr(self, flat[0]), flat[1])

    @property
    def algorithm(self) -> registry.Algorithm:
        """The registered :class:`~scanrl.agents.registry.Algorithm` that ``algo`` names."""
        return registry.get(self.algo)

    def section(self) -> Any:
        """The config section of the algorithm in use (``cfg.dqn`` for DQN, ...)."""
        return getattr(self, self.algo)

    def validate(self) -> None:
        known = registry.names()
        if self.algo not in known:
            raise ValueError(f"unknown algorithm algo = {self.algo!r} (known: {', '.join(known)})")
        if self.extractor not in EXTRACTORS:
            raise ValueError(f"unknown network extractor = {self.extractor!r} (known: {', '.join(EXTRACTORS)})")
        want = self.algorithm.action_space
        if self.env.action_space != want:
            raise ValueError(f"{self.algo} needs env.action_space = {want!r}, got {self.env.action_space!r}")
        for name in ("episodes", "n_envs"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.processes < 0:
            raise ValueError(f"processes must be >= 0 (0: one per core), got {self.processes}")
        if self.shapes < 0 or self.shapes_seed < 0:
            raise ValueError(f"shapes and shapes_seed must be >= 0, got {self.shapes} and {self.shapes_seed}")
        if not 0.0 < self.shape_share < 1.0:
            raise ValueError(f"shape_share must be in (0, 1), got {self.shape_share}")
        if not set(self.shape_sets) <= set(SETS) or len(set(self.shape_sets)) != len(self.shape_sets):
            raise ValueError(f"shape_sets must be distinct letters of ABCDE, got {self.shape_sets!r}")
        self.off_policy.validate()
        if self.collector not in COLLECTORS:
            raise ValueError(f"collector must be one of {', '.join(COLLECTORS)}, got {self.collector!r}")
        if self.target_mesh and (self.processes != 1 or self.collector != "processes"):
            raise ValueError("a target_mesh run steps its envs in one process: set processes = 1")
        for name in registry.names():
            getattr(self, name).validate()
        self.env.validate()

    def target_ids(self) -> list[str]:
        """The target ids the envs draw from (uniformly): ``houses``, then the ``shapes`` (plain, then
        painted with each of ``shape_sets``), repeated so that about ``shape_share`` of the episodes
        are on a shape."""
        houses = list(self.houses)
        if not self.shapes:
            return houses
        from houses3k.shapes.shape import ShapeId

        ids = [ShapeId(self.shapes_seed, i) for i in range(self.shapes)]
        shapes = [s.name for s in ids] + [s.painted(t) for s in ids for t in self.shape_sets]
        if not houses:
            return shapes
        repeat = max(1, round(self.shape_share * len(houses) / ((1 - self.shape_share) * len(shapes))))
        return houses + shapes * repeat

    def store_dir(self) -> str | None:
        """The target store's directory, None for none."""
        if self.target_store == "none":
            return None
        if self.target_store == "auto":
            return str(default_store_dir())
        return self.target_store

    def train_schedule(self) -> tuple[int, int]:
        """DQN/DDPG: :meth:`OffPolicyConfig.train_schedule` for this run's ``n_envs``."""
        return self.off_policy.train_schedule(self.n_envs)


def note_flat_keys(flat: dict[str, Any], where: str) -> None:
    """The one-line deprecation note for section keys given flat."""
    flat_map = _flat_keys()
    moved = ", ".join(f"{k} -> [{flat_map[k][0]}] {flat_map[k][1]}" for k in flat)
    warnings.warn(f"{where}: flat section keys are deprecated, write them in their section: {moved}",
                  FutureWarning, stacklevel=3)


def _sections_of_flat_keys(data: dict[str, Any], where: str) -> dict[str, Any]:
    """A training config's table with the algorithm keys given flat moved into their sections
    (a key given both ways: the section's wins), with the deprecation note naming ``where``."""
    flat_map = _flat_keys()
    flat = {k: v for k, v in data.items() if k in flat_map}
    if not flat:
        return data
    note_flat_keys(flat, where)
    out = {k: v for k, v in data.items() if k not in flat}
    for key, value in flat.items():
        section, name = flat_map[key]
        table = out.setdefault(section, {})
        if isinstance(table, dict):
            out[section] = {name: value, **table}
    return out


def _prepare(cls: type, data: dict[str, Any], where: str) -> dict[str, Any]:
    return _sections_of_flat_keys(data, where) if cls is TrainConfig else data


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    """``cls`` from its table (:func:`groundwork.options.from_dict`; a training config's flat
    keys of before go to their sections)."""
    return from_dict(cls, data, where, prepare=_prepare)


def env_config_from(data: dict[str, Any], where: str) -> EnvConfig:
    """An :class:`~scanrl.config.EnvConfig` from its fields as a dict (a TOML ``[env]`` table or a
    policy card's ``env``); errors name ``where`` and the key. See :meth:`EnvConfig.from_dict`."""
    return EnvConfig.from_dict(data, where)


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


def parse_settings(pairs: list[str] | tuple[str, ...], where: str = "--set") -> dict[str, Any]:
    """``KEY=VALUE`` pairs (``replay_ratio=0.25``, ``extractor="nature"``, ``dqn.learning_rate=3e-4``)
    as the nested table they set, each value read as TOML (a bare word as a string). The keys and
    types are checked against :class:`TrainConfig`; a ValueError names the pair and the problem."""
    lines = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ValueError(f"{where} {pair!r}: expected KEY=VALUE")
        value = value.strip()
        try:
            tomllib.loads(f"v = {value}")
        except tomllib.TOMLDecodeError:
            value = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'   # a bare word: a string
        lines.append(f"{key.strip()} = {value}")
    try:
        table = tomllib.loads("\n".join(lines))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where}: {exc} (in {', '.join(pairs)})") from None
    check_settings(table, where)
    return table


def check_settings(table: dict[str, Any], where: str) -> None:
    """A ValueError naming ``where`` and the key where ``table`` (a setup's or ``--set``'s
    fields) holds a key or a type :class:`TrainConfig` does not take."""
    _build(TrainConfig, table, where)


def with_settings(cfg: TrainConfig, table: dict[str, Any]) -> TrainConfig:
    """``cfg`` with the fields of ``table`` (:func:`parse_settings`) replaced; a section's table
    (``dqn``, ``env``, ...) replaces only the keys it gives."""
    top = {}
    for key, value in table.items():
        current = getattr(cfg, key)
        top[key] = dataclasses.replace(current, **value) if dataclasses.is_dataclass(current) else value
    out = dataclasses.replace(cfg, **top)
    out.validate()
    return out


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
