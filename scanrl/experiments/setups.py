"""The experiments' setups: the paper's numbers, labels, and the trained runs and evaluation envs
they share."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from scanrl.agents.runconfig import load_config
from scanrl.agents.train import make_env, read_episodes, train
from scanrl.limits import EVAL_STEPS

#: the paper's numbers (Table 1 and Table 2): setup -> (steps Circ1, Circ2, Circ3, Scan-RL), distance
PAPER = {
    "single_2lv_45": ((23, 12, 8, 7), (1087, 663, 511, 410)),
    "single_2lv_22_5": ((44, 23, 13, 12), (1163, 702, 493, 417)),
    "single_3lv_45": ((24, 13, 9, 8), (1098, 688, 521, 435)),
    "single_3lv_22_5": ((43, 24, 18, 15), (1082, 727, 641, 533)),
    "single_continuous_125": ((23, 12, 8, 7), None),
    "single_continuous_150": ((24, 13, 9, 7), None),
}
LABELS = {
    "single_2lv_45": "2 levels, 45 deg", "single_2lv_22_5": "2 levels, 22.5 deg",
    "single_3lv_45": "3 levels, 45 deg", "single_3lv_22_5": "3 levels, 22.5 deg",
    "single_continuous_125": "continuous, max distance 125", "single_continuous_150": "continuous, max distance 150",
    "bunny": "Stanford Bunny, 22.5 deg",
}
TABLE1 = ("single_2lv_45", "single_2lv_22_5", "single_3lv_45", "single_3lv_22_5")
TABLE2 = ("single_continuous_125", "single_continuous_150")


def trained(setup: str, runs: str | Path, seed: int, episodes: int | None, **overrides):
    """The setup's training run of ``seed`` under ``runs`` (trained, or resumed, on first use)."""
    cfg = load_config(setup, seed=seed, name=f"{setup}_s{seed}", episodes=episodes, **overrides)
    return cfg, train(cfg, out=runs)


def eval_env(cfg):
    """The env of ``cfg`` with the evaluation's step limit."""
    return make_env(dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, max_steps=EVAL_STEPS)))


def episodes(run_dir: Path) -> list[dict]:
    """A training run's ``episodes.csv`` rows."""
    return read_episodes(Path(run_dir) / "episodes.csv")
