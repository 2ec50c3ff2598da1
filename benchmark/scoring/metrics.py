"""Per-episode scores.

Coverage curves are fractions, index 0 the coverage after the first view (before any action),
index t after action t. A curve that ended early (the terminal coverage was reached) is held at
its last value for the steps it did not take, since a solved scan stays solved.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from scanrl.limits import CURVE_STEPS


def padded_curve(coverage, steps: int) -> np.ndarray:
    """Coverage after actions 1..``steps`` (shape (steps,)), held at the last value."""
    c = np.asarray(coverage, dtype=np.float64)
    if c.size == 0:
        raise ValueError("empty coverage curve")
    after = c[1:steps + 1]
    if after.size < steps:
        after = np.concatenate([after, np.full(steps - after.size, c[-1])])
    return after


def coverage_auc(coverage, steps: int = CURVE_STEPS) -> float:
    """Area under the coverage-per-step curve over ``steps`` actions, normalised to [0, 1]:
    the mean coverage after actions 1..steps (GenNBV's AUC)."""
    return float(padded_curve(coverage, steps).mean())


def final_coverage(coverage, steps: int = CURVE_STEPS) -> float:
    """Coverage after ``steps`` actions (or the last value, if the episode stopped earlier)."""
    return float(padded_curve(coverage, steps)[-1])


def chamfer(reconstruction: np.ndarray, ground_truth: np.ndarray) -> tuple[float, float, float]:
    """(symmetric Chamfer distance, accuracy, completeness) in the points' units: accuracy is the
    mean distance from each reconstructed point to the nearest GT point, completeness from each
    GT point to the nearest reconstructed point, Chamfer their mean. ``inf`` if nothing was
    reconstructed."""
    rec = np.asarray(reconstruction, dtype=np.float64).reshape(-1, 3)
    gt = np.asarray(ground_truth, dtype=np.float64).reshape(-1, 3)
    if len(rec) == 0:
        return float("inf"), float("inf"), float("inf")
    acc = float(cKDTree(gt).query(rec)[0].mean())
    comp = float(cKDTree(rec).query(gt)[0].mean())
    return 0.5 * (acc + comp), acc, comp


@dataclass
class EpisodeScore:
    """The scores of one episode (distances in scene units; ``*_m`` in metres of the house)."""

    policy: str
    house: str
    solved: bool
    steps: int
    distance: float
    final_coverage_30: float
    auc_30: float
    chamfer: float
    chamfer_m: float
    accuracy: float
    coverage: list[float]

    def as_row(self) -> dict:
        d = dict(self.__dict__)
        d["coverage"] = " ".join(f"{c:.4f}" for c in self.coverage)
        return d


def score_episode(result, reconstruction: np.ndarray, gt_points: np.ndarray, scale: float,
                  horizon: int = CURVE_STEPS) -> EpisodeScore:
    """Scores of a :class:`scanrl.baselines.EpisodeResult`; ``scale`` is units per metre."""
    ch, acc, _ = chamfer(reconstruction, gt_points)
    return EpisodeScore(policy=result.policy, house=result.house, solved=bool(result.solved), steps=int(result.steps),
                        distance=float(result.distance), final_coverage_30=final_coverage(result.coverage, horizon),
                        auc_30=coverage_auc(result.coverage, horizon), chamfer=ch, chamfer_m=ch / scale,
                        accuracy=acc, coverage=[float(c) for c in result.coverage])


def view_efficiency(solved: bool, fewest: int, steps: int) -> float:
    """SPL-style view efficiency of one episode: ``solved * fewest / max(fewest, steps)``, 0 when
    unsolved. ``fewest`` is the ceiling's step count for the house; an episode that beats it
    counts 1 (see :func:`beats_ceiling`: the search missed a shorter sequence)."""
    if fewest < 1:
        raise ValueError(f"fewest steps must be >= 1, got {fewest}")
    if not solved:
        return 0.0
    return fewest / max(fewest, steps)


def beats_ceiling(solved: bool, fewest: int, steps: int) -> bool:
    """Whether a solved episode took fewer steps than the ceiling found: worth reporting."""
    return bool(solved) and steps < fewest


def normalized_auc(auc: float, auc_random: float, auc_ceiling: float) -> float:
    """AUC@30 on a 0-100 scale between the random policy (0) and the ceiling (100) on the same
    house: ``100 * (auc - auc_random) / (auc_ceiling - auc_random)``; it can leave [0, 100]."""
    span = auc_ceiling - auc_random
    if not span > 0:
        raise ValueError(f"the ceiling's AUC ({auc_ceiling:.4f}) must exceed the random policy's ({auc_random:.4f})")
    return 100.0 * (auc - auc_random) / span
