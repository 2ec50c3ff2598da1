"""A policy file's card: ``NAME.json`` beside ``NAME.onnx``, saying what the policy drives and
how it was made, so that the file carries its env wherever it goes.

A card holds the env config the policy was trained in (``env``: ``EnvConfig.from_card`` reads
it back), its action space and observation, the algorithm and network, the training run (its
config, episodes and env steps where the run directory is known), the dataset it trained on and
the versions of the package and the generator. ``scanrl export`` writes one;
``scanrl eval`` and ``benchmark submit`` read it; ``benchmark generalist`` writes a card with the
same keys and the policy's scores.
"""
from __future__ import annotations

import csv
import dataclasses
import json
from importlib import resources
from pathlib import Path
from typing import Any

from groundwork.atomic import write_text
from groundwork.version import __version__
from houses3k.release import RELEASED_DATASET
from houses3k.version import GENERATOR_VERSION
from scanrl.agents.policy_file import policy_digest
from scanrl.config import EnvConfig


def shipped_policy(split: str = "geometry") -> Path:
    """The policy the package ships for ``split`` (``scanrl_SPLIT.onnx``, its card beside it):
    the generalist trained on every batch's train houses of that split."""
    path = Path(str(resources.files("scanrl") / "policies" / f"scanrl_{split}.onnx")).resolve()
    if not path.is_file():
        known = sorted(p.stem.removeprefix("scanrl_") for p in path.parent.glob("scanrl_*.onnx"))
        raise FileNotFoundError(f"no shipped policy for the {split!r} split (shipped: {', '.join(known) or 'none'})")
    return path


def card_path(policy: str | Path) -> Path:
    """Where the card of ``policy`` (``NAME.onnx``) is: ``NAME.json`` beside it."""
    return Path(policy).with_suffix(".json")


def run_dir_of(policy_zip: str | Path) -> Path | None:
    """The ``scanrl train`` run directory a policy file came from (``policy.zip``, ``best.zip``
    or ``snapshots/NN.zip`` in it), None if there is no ``config.toml`` to say so."""
    p = Path(policy_zip).resolve()
    for d in (p.parent, p.parent.parent):
        if (d / "config.toml").is_file():
            return d
    return None


def _training(run_dir: Path) -> dict[str, Any]:
    rows = []
    if (run_dir / "episodes.csv").exists():
        with open(run_dir / "episodes.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    made_by = run_dir / "generator_version"
    return {"run": run_dir.name, "episodes": len(rows), "env_steps": int(rows[-1]["timesteps"]) if rows else 0,
            "wall_s": float(rows[-1]["wall_s"]) if rows else 0.0,
            "generator_version": made_by.read_text().strip() if made_by.exists() else GENERATOR_VERSION}


def make_card(onnx_path: str | Path, *, env: EnvConfig, algorithm: str, network: str, source: str | Path | None = None,
              config: dict[str, Any] | None = None, run_dir: str | Path | None = None) -> dict[str, Any]:
    """The card of ``onnx_path``: see the module doc. ``source``: the model file it was
    exported from; ``config``: the training config as a dict; ``run_dir``: the run directory."""
    onnx_path = Path(onnx_path)
    card: dict[str, Any] = {
        "name": onnx_path.stem, "file": onnx_path.name, "sha256": policy_digest(onnx_path),
        "algorithm": algorithm, "network": network, "action_space": env.action_space,
        "observation": f"(N, {env.frame_stack}, {env.image_size}, {env.image_size}) uint8",
        # the env as EnvConfig.from_card reads it back (a field left at None is its default)
        "env": {k: v for k, v in dataclasses.asdict(env).items() if v is not None},
        "dataset_hash": RELEASED_DATASET["dataset_hash"], "generator_version": GENERATOR_VERSION,
        "versions": {"package": __version__, "generator": GENERATOR_VERSION},
    }
    if source is not None:
        card["source"], card["source_sha256"] = Path(source).name, policy_digest(source)
    if config is not None:
        card["config"] = config
    if run_dir is not None:
        card["training"] = _training(Path(run_dir))
    return card


def write_card(onnx_path: str | Path, card: dict[str, Any]) -> Path:
    """Write ``card`` beside ``onnx_path``, atomically; returns its path."""
    path = card_path(onnx_path)
    write_text(path, json.dumps(card, indent=1, sort_keys=True) + "\n")
    return path


def read_card(policy: str | Path) -> dict[str, Any] | None:
    """The card beside ``policy``, None if there is none; a ValueError naming the file if it
    is not a card."""
    path = card_path(policy)
    if not path.exists():
        return None
    try:
        card = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not a policy card (bad JSON: {exc})") from None
    if not isinstance(card, dict) or not isinstance(card.get("env"), dict):
        raise ValueError(f"{path}: not a policy card (no 'env' table)")
    return card


def policy_sensor(policy: str | Path) -> str:
    """The sensor (:mod:`scanrl.sensors`) ``policy`` (an ONNX or SB3 file) was trained with: its
    card's env's (``NAME.json`` beside an ONNX; a run's ``config.toml`` for SB3), ``gray`` where
    it declares none."""
    import tomllib

    from scanrl.sensors import check_sensor

    p = Path(policy)
    if p.suffix == ".zip":
        run = run_dir_of(p)
        env = tomllib.loads((run / "config.toml").read_text()).get("env", {}) if run is not None else {}
    else:
        env = (read_card(p) or {}).get("env") or {}
    sensor = env.get("sensor", "gray")
    check_sensor(sensor)
    return sensor
