"""Leaderboard tracks: which houses a submission is scored on, and with which env.

- ``geometry`` / ``random``: the test houses of that split in every batch (300 each), with the
  batch's terminal coverage, 50 steps.
- ``gennbv``: batch 12, set A, houses 1-50; 30 steps, no early stop.
- ``hidden``: 5 houses a batch (60) generated with a dataset seed only the operator holds, so
  nobody can train on them: ``HOUSES3K_HIDDEN_SEED`` in the environment or ``hidden_seed`` in
  ``~/.config/houses3k/leaderboard.toml``; never in the repository.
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

TRACKS = ("geometry", "random", "gennbv", "hidden")
HIDDEN_PER_BATCH = 5
OPERATOR_CONFIG = Path.home() / ".config" / "houses3k" / "leaderboard.toml"


@dataclass(frozen=True)
class Episodes:
    """A group of houses scored with one env config; ``dataset_seed`` builds the houses."""

    houses: tuple[str, ...]
    env: EnvConfig


def hidden_seed() -> int:
    env = os.environ.get("HOUSES3K_HIDDEN_SEED")
    if env is not None:
        try:
            return int(env)
        except ValueError:
            raise ValueError(f"HOUSES3K_HIDDEN_SEED must be an integer, got {env!r}") from None
    if OPERATOR_CONFIG.exists():
        try:
            return int(tomllib.loads(OPERATOR_CONFIG.read_text())["hidden_seed"])
        except (KeyError, ValueError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"{OPERATOR_CONFIG}: needs an integer hidden_seed ({exc})") from None
    raise ValueError("the hidden track needs the operator's seed: set HOUSES3K_HIDDEN_SEED or hidden_seed in "
                     f"{OPERATOR_CONFIG} (it is never in the repository)")


def hidden_ceilings_path() -> Path:
    """Where the operator keeps the hidden track's ceilings (never in the repository):
    ``HOUSES3K_HIDDEN_CEILINGS``, else ``hidden_ceilings`` in the operator's config, else
    ``ceilings/hidden.json`` beside that config."""
    env = os.environ.get("HOUSES3K_HIDDEN_CEILINGS")
    if env:
        return Path(env)
    if OPERATOR_CONFIG.exists():
        try:
            given = tomllib.loads(OPERATOR_CONFIG.read_text()).get("hidden_ceilings")
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{OPERATOR_CONFIG}: not TOML ({exc})") from None
        if given:
            return Path(given).expanduser()
    return OPERATOR_CONFIG.parent / "ceilings" / "hidden.json"


def track_size(track: str) -> int:
    """Houses of the whole track (the hidden one's count needs no seed)."""
    if track == "hidden":
        return HIDDEN_PER_BATCH * N_BATCHES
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
        seed = hidden_seed()
        groups = []
        for b in BATCHES:
            rng = rng_for("hidden-track", seed, b)
            nums = sorted(int(n) + 1 for n in rng.choice(50, HIDDEN_PER_BATCH, replace=False))
            houses = tuple(str(HouseId(b, SETS[int(rng.integers(5))], n)) for n in nums)
            env = protocol.env_config("random", b, kind)
            groups.append(Episodes(cut(houses), replace(env, seed=seed)))
        return groups
    raise ValueError(f"unknown track {track!r} (known: {', '.join(TRACKS)})")
