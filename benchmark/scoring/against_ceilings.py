"""A track's scores under protocols 2 and 3: every episode measured against its house's ceiling,
every row summarised with intervals.

Per episode (:func:`ceiling_scores`): ``view_efficiency`` (SPL-style, against the fewest steps),
``beats_ceiling``, ``normalized_auc_30`` (0 the random policy, 100 the ceiling), ``coverage_5``
and ``coverage_10``. Per row (:func:`geometry_intervals`): for each of those, the mean and the IQM
with a 95% stratified-bootstrap interval over geometries (:mod:`benchmark.scoring.intervals`), and the
per-geometry scores of the track's ranking metric, which the leaderboard compares rows with.

The paper's tracks (geometry, random, hidden), whose episodes end at the terminal coverage, rank
by view efficiency; the gennbv track, which never stops early, by normalized AUC@30.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from benchmark.scoring.ceilings import load_ceilings
from benchmark.scoring.evaluate import episode_means, evaluate_player, player_sensor
from benchmark.scoring.intervals import geometry_scores, iqm, mean, stratified_interval
from benchmark.scoring.metrics import beats_ceiling, final_coverage, normalized_auc, padded_curve, view_efficiency
from benchmark.tracks import track_episodes

#: The metrics every protocol-2 row carries, each with its mean, IQM and intervals.
METRICS_V2 = ("view_efficiency", "normalized_auc_30", "coverage_5", "coverage_10")


def ranking_metric(track: str) -> str:
    """The metric a track ranks by."""
    return "normalized_auc_30" if track == "gennbv" else "view_efficiency"


def ceiling_scores(row: dict[str, Any], ceiling: dict[str, Any]) -> dict[str, Any]:
    """One episode's scores against its house's ``ceiling``. ``row``: an evaluated episode, its
    ``coverage`` a space-separated curve or a list, or a scored episode kept without its curve
    (a seed file's: its ``coverage_5`` and ``coverage_10``, which no ceiling changes, are kept)."""
    cov = row.get("coverage")
    if cov is None:
        early = {"coverage_5": float(row["coverage_5"]), "coverage_10": float(row["coverage_10"])}
    else:
        curve = [float(c) for c in (cov.split() if isinstance(cov, str) else cov)]
        early = {"coverage_5": final_coverage(curve, 5), "coverage_10": final_coverage(curve, 10)}
    solved, steps, fewest = bool(row["solved"]), int(row["steps"]), ceiling.get("fewest")
    if fewest is None:
        # no sequence reaches the goal (the gennbv track never stops, or the search found none):
        # a solved episode then beats the ceiling, an unsolved one scores 0
        ve, beats = (1.0 if solved else 0.0), solved and ceiling["goal"] < 1.0
    else:
        ve, beats = view_efficiency(solved, int(fewest), steps), beats_ceiling(solved, int(fewest), steps)
    return {"fewest": fewest, "view_efficiency": ve, "beats_ceiling": bool(beats),
            "normalized_auc_30": normalized_auc(float(row["auc_30"]), float(ceiling["random_auc_30"]),
                                                float(ceiling["auc_30"])), **early}


def with_ceilings(rows: list[dict[str, Any]], ceilings: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Each episode row with its :func:`ceiling_scores`; a house without a ceiling is an error
    that names it."""
    missing = sorted({r["house"] for r in rows} - set(ceilings))
    if missing:
        raise KeyError(f"no ceiling for {len(missing)} house(s) of the track, e.g. {missing[0]}: the ceiling file "
                       "does not cover the track")
    return [{**r, **ceiling_scores(r, ceilings[r["house"]])} for r in rows]


def geometry_intervals(rows: list[dict[str, Any]], track: str, reps: int = 2000) -> dict[str, Any]:
    """The protocol-2 summary of a row's episodes (each with :func:`ceiling_scores`): per metric
    its mean and IQM, each ``{"value", "lo", "hi"}``; ``beats_ceiling`` (episodes that took fewer
    steps than the ceiling); ``ranking_metric``; ``units``: the ranking metric per batch and
    geometry (the resampled units); ``houses``: the ranking metric per house (the performance
    profile's)."""
    out: dict[str, Any] = {"ranking_metric": ranking_metric(track),
                           "beats_ceiling": int(sum(bool(r["beats_ceiling"]) for r in rows)), "metrics": {}}
    for m in METRICS_V2:
        strata = geometry_scores({r["house"]: r[m] for r in _by_house(rows, m)})
        out["metrics"][m] = {"mean": stratified_interval(strata, mean, reps).as_dict(),
                             "iqm": stratified_interval(strata, iqm, reps).as_dict()}
        if m == out["ranking_metric"]:
            out["units"] = {str(b): g for b, g in strata.items()}
            out["houses"] = {r["house"]: r[m] for r in _by_house(rows, m)}
    return out


def _by_house(rows: list[dict[str, Any]], metric: str) -> list[dict[str, Any]]:
    """One entry a house: a house scored twice (it should not be) keeps its mean."""
    acc: dict[str, list[float]] = {}
    for r in rows:
        acc.setdefault(r["house"], []).append(float(r[metric]))
    return [{"house": h, metric: float(np.mean(v))} for h, v in acc.items()]


def scored_stats(rows: list[dict[str, Any]], track: str, reps: int = 2000) -> tuple[list[dict[str, Any]], dict]:
    """Episodes scored before (a batch's or a table's with their coverage curves, or a seed
    file's kept episodes) against the shipped ceilings of ``track``, under the current protocol:
    the rows with their :func:`ceiling_scores` and their :func:`geometry_intervals`. A
    CeilingError where the track has no ceilings for the current dataset."""
    scored = with_ceilings(rows, load_ceilings(track))
    return scored, geometry_intervals(scored, track, reps)


def interval_text(iv: dict[str, float], scale: float = 1.0, digits: int = 3) -> str:
    """``value [lo, hi]`` of an interval dict."""
    return f"{scale * iv['value']:.{digits}f} [{scale * iv['lo']:.{digits}f}, {scale * iv['hi']:.{digits}f}]"


def score_track(player: str, track: str, kind: str = "discrete", max_houses: int = 0, workers: int = 0,
                progress: bool = False, on_group: Callable[[int, int], None] | None = None,
                sensor: str | None = None) -> dict[str, Any]:
    """Score ``player`` (a baseline's name or a policy file) on every house of ``track`` under
    the current protocol, a policy through ``sensor``, else the sensor its card declares: ``{"summary", "stats",
    "curve", "episodes", "sensor"}`` (``sensor`` None for a baseline). ``summary``: the protocol-1 means
    with the protocol-2 metrics' means; ``stats``: :func:`geometry_intervals`; ``curve``: the mean
    coverage after each step (steps 0..horizon); ``episodes``: every episode with its
    :func:`ceiling_scores`. The ceilings are loaded first: a track without them fails before any
    scoring. ``on_group(done, total)`` is called after each group of houses."""
    ceilings = load_ceilings(track)
    groups = list(track_episodes(track, kind, max_houses))
    total, rows = sum(len(g.houses) for g in groups), []
    if on_group is not None:
        on_group(0, total)
    for group in groups:
        rows += evaluate_player(player, list(group.houses), group.env, workers=workers, progress=progress,
                                desc=f"{track} {len(rows)}/{total}", sensor=sensor)
        if on_group is not None:
            on_group(len(rows), total)
    coverages = [[float(c) for c in r["coverage"].split()] for r in rows]
    horizon = max(len(c) for c in coverages) - 1
    curves = [padded_curve(c, horizon) for c in coverages]
    first = float(np.mean([c[0] for c in coverages]))
    curve = [first] + [float(x) for x in np.mean(curves, axis=0)]
    rows = with_ceilings(rows, ceilings)
    summary, stats = episode_means(rows), geometry_intervals(rows, track)
    summary.update({m: stats["metrics"][m]["mean"]["value"] for m in METRICS_V2})
    return {"summary": summary, "stats": stats, "curve": curve, "episodes": rows,
            "sensor": player_sensor(player, sensor)}
