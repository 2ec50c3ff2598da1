"""Benchmark v2's measures: view efficiency and normalised AUC against a house's ceiling, and
intervals over geometries stratified by batch that say when two rows are tied."""
import numpy as np
import pytest

from benchmark.scoring.intervals import (
    geometry_scores,
    iqm,
    mean,
    probability_of_improvement,
    rank_rows,
    stratified_interval,
)
from benchmark.scoring.metrics import beats_ceiling, coverage_auc, normalized_auc, view_efficiency


def test_view_efficiency_against_the_ceiling():
    assert view_efficiency(True, 8, 8) == 1.0                 # the ceiling's own sequence
    assert view_efficiency(True, 8, 16) == 0.5                # twice its steps
    assert view_efficiency(False, 8, 8) == 0.0                # unsolved
    assert view_efficiency(True, 8, 6) == 1.0 and beats_ceiling(True, 8, 6) and not beats_ceiling(True, 8, 8)
    with pytest.raises(ValueError):
        view_efficiency(True, 0, 3)


def test_normalized_auc_is_0_for_random_and_100_for_the_ceiling():
    ceiling = [0.3, 0.6, 0.8, 0.95, 0.97]
    random = [0.3, 0.32, 0.4, 0.41, 0.5]
    a_c, a_r = coverage_auc(ceiling), coverage_auc(random)
    assert normalized_auc(a_r, a_r, a_c) == 0.0 and normalized_auc(a_c, a_r, a_c) == pytest.approx(100.0)
    assert 0 < normalized_auc(coverage_auc([0.3, 0.5, 0.7, 0.9, 0.96]), a_r, a_c) < 100
    with pytest.raises(ValueError, match="must exceed"):
        normalized_auc(0.5, 0.6, 0.6)


def _houses(score_of, batches=(1, 2, 3), geometries=range(1, 6), sets="ABCDE"):
    return {f"BAT{b}_SET{s}_HOUSE{g}": score_of(b, g, s) for b in batches for g in geometries for s in sets}


def test_the_unit_is_the_geometry_and_the_strata_are_batches():
    units = geometry_scores(_houses(lambda b, g, s: g + (0.1 if s == "A" else 0.0)))
    assert sorted(units) == [1, 2, 3] and len(units[1]) == 5
    assert units[2]["BAT2_HOUSE3"] == pytest.approx(3.02)   # the mean over its 5 sets
    seeds = geometry_scores({"BAT1_SETA_HOUSE1": [1.0, 3.0], "BAT1_SETB_HOUSE1": [2.0]})
    assert seeds == {1: {"BAT1_HOUSE1": 2.0}}


def test_identical_rows_are_tied_and_a_row_better_everywhere_is_not():
    rng = np.random.default_rng(0)
    base = _houses(lambda b, g, s: float(rng.uniform(0.5, 0.9)))
    same = dict(base)
    better = {h: v + 0.3 for h, v in base.items()}
    units = {k: geometry_scores(v) for k, v in (("a", base), ("b", same), ("c", better))}
    ivs = {k: stratified_interval(u, iqm, reps=500) for k, u in units.items()}
    assert ivs["a"].lo <= ivs["a"].value <= ivs["a"].hi and ivs["a"].hi > ivs["a"].lo
    assert ivs["a"].overlaps(ivs["b"]) and not ivs["c"].overlaps(ivs["a"])
    rows = rank_rows(ivs)
    assert [r["name"] for r in rows][0] == "c" and not rows[0]["tied"] and rows[1]["tied"] and rows[2]["tied"]
    assert probability_of_improvement(units["c"], units["a"]) > 0.9
    assert probability_of_improvement(units["a"], units["b"]) == pytest.approx(0.5, abs=0.1)
    assert stratified_interval(units["a"], mean, reps=200, seed=1) == stratified_interval(units["a"], mean, reps=200,
                                                                                           seed=1)


def test_the_interval_narrows_with_more_geometries_not_more_sets():
    rng = np.random.default_rng(1)
    few = geometry_scores(_houses(lambda b, g, s: float(rng.normal(g % 3, 0.01)), geometries=range(1, 4)))
    many = geometry_scores(_houses(lambda b, g, s: float(rng.normal(g % 3, 0.01)), geometries=range(1, 31)))
    w_few, w_many = (stratified_interval(u, mean, reps=800) for u in (few, many))
    assert (w_many.hi - w_many.lo) < 0.6 * (w_few.hi - w_few.lo)
