"""Leaderboard tracks: which houses a submission is scored on, and with which env.

- ``geometry`` / ``random``: the test houses of that split in every batch (300 each), with the
  batch's terminal coverage, 50 steps.
- ``gennbv``: batch 12, set A, houses 1-50; 30 steps, no early stop.
- ``hidden``: 5 houses a batch (60) generated with a dataset seed only the operator holds, so
  nobody can train on them: ``HOUSES3K_HIDDEN_SEED`` in the environment or ``hidden_seed`` in
  ``~/.config/houses3k/leaderboard.toml``; never in the repository.
- ``outside``: what is not a house, never trained on: :data:`OUTSIDE_SHAPES` shapes of
  houses3k.shapes of a shapes seed only the operator holds (``HOUSES3K_OUTSIDE_SEED`` or
  ``outside_seed``; not 0, the seed training mixes shapes from) and the Stanford Bunny; the paper's
  multi-house env at its default terminal coverage, 50 steps.

The hidden and outside tracks are the operator's (:data:`OPERATOR_TRACKS`): their seeds and their
ceilings stay with the operator.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

import tomllib

from benchmark.protocol import Protocol
from benchmark.splits import load_split
from groundwork.seeding import rng_for
from houses3k.model.ids import BATCHES, N_BATCHES, SETS, HouseId
from scanrl.config import EnvConfig

TRACKS = ("geometry", "random", "gennbv", "hidden", "outside")
#: tracks made from a seed only the operator holds
OPERATOR_TRACKS = ("hidden", "outside")
HIDDEN_PER_BATCH = 5
OUTSIDE_SHAPES = 50
#: the shapes seed training mixes shapes from (TrainConfig.shapes_seed's default): never the outside track's
TRAINING_SHAPES_SEED = 0
OPERATOR_CONFIG = Path.home() / ".config" / "houses3k" / "leaderboard.toml"


@dataclass(frozen=True)
class Episodes:
    """A group of houses scored with one env config; ``dataset_seed`` builds the houses."""

    houses: tuple[str, ...]
    env: EnvConfig


def _operator_config() -> dict:
    if not OPERATOR_CONFIG.exists():
        return {}
    try:
        return tomllib.loads(OPERATOR_CONFIG.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{OPERATOR_CONFIG}: not TOML ({exc})") from None


def operator_seed(track: str) -> int:
    """The seed of an operator's track (``hidden``: the dataset seed of its houses; ``outside``:
    the shapes seed): ``HOUSES3K_<TRACK>_SEED`` in the environment, else ``<track>_seed`` in the
    operator's config; a ValueError saying where to set it (it is never in the repository)."""
    var, key = f"HOUSES3K_{track.upper()}_SEED", f"{track}_seed"
    given = os.environ.get(var)
    where = var
    if given is None and key in (conf := _operator_config()):
        given, where = conf[key], f"{OPERATOR_CONFIG}: {key}"
    if given is None:
        raise ValueError(f"the {track} track needs the operator's seed: set {var} or {key} in {OPERATOR_CONFIG} "
                         "(it is never in the repository)")
    try:
        seed = int(given)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be an integer, got {given!r}") from None
    if track == "outside" and seed == TRAINING_SHAPES_SEED:
        raise ValueError(f"{where}: the outside track's shapes seed cannot be {TRAINING_SHAPES_SEED}, the seed "
                         "training mixes shapes from (its shapes would not be unseen)")
    return seed


def operator_ceilings_path(track: str) -> Path:
    """Where the operator keeps an operator track's ceilings (never in the repository):
    ``HOUSES3K_<TRACK>_CEILINGS``, else ``<track>_ceilings`` in the operator's config, else
    ``ceilings/<track>.json`` beside that config."""
    env = os.environ.get(f"HOUSES3K_{track.upper()}_CEILINGS")
    if env:
        return Path(env)
    given = _operator_config().get(f"{track}_ceilings")
    if given:
        return Path(given).expanduser()
    return OPERATOR_CONFIG.parent / "ceilings" / f"{track}.json"


def outside_targets(seed: int) -> tuple[str, ...]:
    """The outside track's target ids for shapes seed ``seed``: its shapes, then the bunny."""
    from houses3k.shapes.shape import ShapeId
    from scanrl.targets import BUNNY_ID

    return (*(ShapeId(seed, i).name for i in range(OUTSIDE_SHAPES)), BUNNY_ID)


def track_size(track: str) -> int:
    """Houses of the whole track (the hidden one's count needs no seed)."""
    if track == "hidden":
        return HIDDEN_PER_BATCH * N_BATCHES
    if track == "outside":
        return OUTSIDE_SHAPES + 1
    return sum(len(g.houses) for g in track_episodes(track))


def track_episodes(
    track: str, kind: str = "discrete", max_houses: int = 0, protocol: Protocol = Protocol()
) -> list[Episodes]:
    """The track's houses, grouped by env config; ``max_houses`` > 0 keeps that many per group
    (for quick runs and tests: such rows say how many episodes they scored)."""

    def cut(hs):
        return tuple(hs[:max_houses] if max_houses else hs)

    if track in ("geometry", "random"):
        groups = []
        for b in BATCHES:
            env = protocol.env_config(track, b, kind)
            groups.append(Episodes(cut(load_split(track, b).test), env))
        return groups
    if track == "gennbv":
        return [Episodes(cut(load_split("gennbv", 0).test), protocol.env_config("gennbv", 12, kind))]
    if track == "hidden":
        seed = operator_seed("hidden")
        groups = []
        for b in BATCHES:
            rng = rng_for("hidden-track", seed, b)
            nums = sorted(int(n) + 1 for n in rng.choice(50, HIDDEN_PER_BATCH, replace=False))
            houses = tuple(str(HouseId(b, SETS[int(rng.integers(5))], n)) for n in nums)
            env = protocol.env_config("random", b, kind)
            groups.append(Episodes(cut(houses), replace(env, seed=seed)))
        return groups
    if track == "outside":
        return [Episodes(cut(outside_targets(operator_seed("outside"))), protocol.env_config("random", 1, kind))]
    raise ValueError(f"unknown track {track!r} (known: {', '.join(TRACKS)})")
