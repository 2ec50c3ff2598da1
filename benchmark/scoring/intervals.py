"""How sure a score is: the mean and the interquartile mean (IQM) of a track's episodes with 95%
stratified-bootstrap intervals, ties between rows whose intervals overlap, and the probability
that one row improves on another (the estimators rliable made the field's convention).

The unit resampled is the geometry, not the house: the 5 texture sets of a geometry share its
shape, coverage depends only on shape and path, and a policy often gives the same curve in every
set, so houses are not independent. A geometry's score is the mean over its houses (and over
training seeds, where a row has several). The strata are the batches: each bootstrap replicate
resamples the geometries of every batch within that batch, so that every replicate keeps the
track's mix of batches, however many geometries each holds. Targets that are not houses (the
outside track's) are each their own unit, in one stratum of their own (:func:`stratum`).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.stats import trim_mean

from houses3k.model.ids import parse_house_id

#: the fewest geometries over which an interval is read as saying something: with fewer, the
#: bootstrap resamples too few units for its spread to be trusted (the rule of thumb of ~30)
MIN_GEOMETRIES = 30


def iqm(x: np.ndarray) -> float:
    """The interquartile mean: the mean of the middle 50% of the values."""
    return float(trim_mean(np.asarray(x, dtype=np.float64), 0.25))


def mean(x: np.ndarray) -> float:
    return float(np.mean(x))


#: The stratum of targets that are not houses (the outside track's shapes and meshes): batch 0.
OUTSIDE_STRATUM = 0


def stratum(target: str) -> tuple[int, str]:
    """(stratum, unit) of a target id: a house's (batch, geometry), each geometry a unit resampled
    with its texture sets; a shape or mesh is its own unit in stratum :data:`OUTSIDE_STRATUM`."""
    try:
        h = parse_house_id(target)
    except ValueError:
        from scanrl.targets import target_kind

        target_kind(target)   # an id of no known form fails here, naming the forms
        return OUTSIDE_STRATUM, target
    return h.batch, h.geometry_key


def geometry_scores(scores: Mapping[str, float | Iterable[float]]) -> dict[int, dict[str, float]]:
    """House id -> score (or a seed's scores) -> batch -> geometry -> the mean over its houses and
    seeds: the units that are resampled."""
    sums: dict[tuple[int, str], list[float]] = {}
    for house, value in scores.items():
        vals = [float(value)] if np.isscalar(value) else [float(v) for v in value]
        sums.setdefault(stratum(house), []).extend(vals)
    out: dict[int, dict[str, float]] = {}
    for (batch, geometry), vals in sorted(sums.items()):
        out.setdefault(batch, {})[geometry] = float(np.mean(vals))
    return out


@dataclass(frozen=True)
class Interval:
    """A statistic and its 95% interval (``lo``, ``hi``)."""

    value: float
    lo: float
    hi: float

    def overlaps(self, other: Interval) -> bool:
        return self.lo <= other.hi and other.lo <= self.hi

    def as_dict(self) -> dict[str, float]:
        return {"value": self.value, "lo": self.lo, "hi": self.hi}


def stratified_interval(strata: Mapping[int, Mapping[str, float]], statistic: Callable[[np.ndarray], float] = iqm,
                        reps: int = 2000, seed: int = 0, level: float = 0.95) -> Interval:
    """``statistic`` of every unit, with the percentile interval of ``reps`` stratified bootstrap
    replicates (each stratum's units resampled with replacement within it)."""
    groups = [np.asarray(list(units.values()), dtype=np.float64) for units in strata.values() if units]
    if not groups:
        raise ValueError("no scores to summarise")
    rng = np.random.Generator(np.random.PCG64(seed))
    point = statistic(np.concatenate(groups))
    boot = np.empty(reps)
    for r in range(reps):
        boot[r] = statistic(np.concatenate([g[rng.integers(0, len(g), len(g))] for g in groups]))
    a = (1 - level) / 2
    lo, hi = np.quantile(boot, [a, 1 - a])
    return Interval(point, float(lo), float(hi))


def probability_of_improvement(x: Mapping[int, Mapping[str, float]], y: Mapping[int, Mapping[str, float]]) -> float:
    """P(X > Y): within each batch, the chance that a geometry's score under X exceeds one under
    Y (ties count a half: the Mann-Whitney statistic), averaged over the batches both rows hold."""
    per_batch = []
    for batch in sorted(set(x) & set(y)):
        a = np.asarray(list(x[batch].values()))[:, None]
        b = np.asarray(list(y[batch].values()))[None, :]
        per_batch.append(float(np.mean((a > b) + 0.5 * (a == b))))
    if not per_batch:
        raise ValueError("the two rows share no batch")
    return float(np.mean(per_batch))


def rank_rows(intervals: Mapping[str, Interval]) -> list[dict]:
    """Rows by their statistic, best first: each with its ``rank``, whether it is ``tied`` (its
    interval overlaps the next row's or the previous one's) and its interval."""
    order = sorted(intervals, key=lambda k: -intervals[k].value)
    rows = []
    for i, name in enumerate(order):
        iv = intervals[name]
        near = [intervals[order[j]] for j in (i - 1, i + 1) if 0 <= j < len(order)]
        rows.append({"name": name, "rank": i + 1, "tied": any(iv.overlaps(o) for o in near), **iv.as_dict()})
    return rows
