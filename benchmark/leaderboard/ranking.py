"""A track's rows in rank order, as the page, ``benchmark leaderboard --json`` and the API give them.

Rows scored under the current protocol rank by the track's metric
(:func:`benchmark.scoring.against_ceilings.ranking_metric`: view efficiency on the paper's tracks, normalized AUC@30
on gennbv), by its mean over the track's houses, each with its 95% interval. A row whose interval
overlaps the one above or below it is ``tied`` with it; ``p_better_than_next`` is the
probability that the row's score on a geometry beats the next row's
(:func:`benchmark.scoring.intervals.probability_of_improvement`). Rows of an earlier protocol are kept
and listed, but not ranked among them (``rank`` None): their scores mean something else.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from benchmark.leaderboard.db import rows
from benchmark.protocol import PROTOCOL_VERSION
from benchmark.scoring.against_ceilings import ranking_metric
from benchmark.scoring.ceilings import ceiling_status
from benchmark.scoring.intervals import MIN_GEOMETRIES, Interval, probability_of_improvement
from benchmark.tracks import TRACKS


def _interval(row: dict[str, Any], metric: str, stat: str = "mean") -> Interval:
    d = row["stats"]["metrics"][metric][stat]
    return Interval(float(d["value"]), float(d["lo"]), float(d["hi"]))


def _units(row: dict[str, Any]) -> dict[int, dict[str, float]]:
    return {int(b): g for b, g in row["stats"]["units"].items()}


def rankable(row: dict[str, Any]) -> bool:
    """Whether a row is ranked: scored under the current protocol, with its intervals."""
    return str(row.get("protocol_version")) == PROTOCOL_VERSION and bool(row.get("stats"))


def ranked(track: str, track_rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of ``track``: the current protocol's ranked, best first, each with ``rank``,
    ``metric``, ``interval`` and ``iqm`` (``{"value", "lo", "hi"}``), ``tied``,
    ``p_better_than_next``, ``geometries`` (the units the intervals resample) and
    ``interval_meaningful`` (at least :data:`~benchmark.scoring.intervals.MIN_GEOMETRIES` of
    them); then the others, oldest first, with ``rank`` None and ``unranked``
    saying why."""
    metric = ranking_metric(track)
    now = [r for r in track_rows if rankable(r)]
    now.sort(key=lambda r: (-_interval(r, metric).value, r["id"]))
    out = []
    for i, r in enumerate(now):
        iv = _interval(r, metric)
        near = [_interval(now[j], metric) for j in (i - 1, i + 1) if 0 <= j < len(now)]
        nxt = probability_of_improvement(_units(r), _units(now[i + 1])) if i + 1 < len(now) else None
        geometries = sum(len(g) for g in _units(r).values())
        out.append({**r, "rank": i + 1, "metric": metric, "interval": iv.as_dict(),
                    "iqm": _interval(r, metric, "iqm").as_dict(), "tied": any(iv.overlaps(o) for o in near),
                    "p_better_than_next": nxt, "geometries": geometries,
                    "interval_meaningful": geometries >= MIN_GEOMETRIES})
    for r in sorted((r for r in track_rows if not rankable(r)), key=lambda r: r["id"]):
        out.append({**r, "rank": None, "metric": metric, "interval": None, "iqm": None, "tied": False,
                    "p_better_than_next": None,
                    "unranked": f"scored under protocol {r.get('protocol_version')}, not {PROTOCOL_VERSION}: "
                                "submit the file again to rank it"})
    return out


def _json_safe(x):
    """``x`` with the floats JSON cannot hold (inf, NaN: the Chamfer distance of nothing) as None."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def api_rows(db: str | Path, track: str | None = None) -> list[dict[str, Any]]:
    """Every row of ``track`` (or of every track, track by track) in rank order (:func:`ranked`),
    its curve a list, ready for JSON: what ``benchmark leaderboard --json`` prints and
    ``GET /api/v1/leaderboard`` answers."""
    out = []
    for t in [track] if track else TRACKS:
        for r in ranked(t, rows(db, t)):
            out.append({**r, "curve": json.loads(r["curve"])})
    return _json_safe(out)


def row_sensor(row: dict[str, Any]) -> str | None:
    """The sensor a row was scored through: None for a baseline (it sees no frames), gray for a
    row from before sensors were recorded (all of them saw gray frames)."""
    return None if row["is_baseline"] else (row.get("sensor") or "gray")


def table_text(db: str | Path, track: str | None = None) -> str:
    """The leaderboard as text, a table a track in rank order
    (:func:`ranked`): rank (``=`` where tied), the ranking metric
    with its interval, the sensor a policy saw through (``-`` for a baseline), then the paper's
    columns; rows of an earlier protocol last, unranked.
    Each track's table opens with its ceilings' proof status (:func:`ceiling_status`)."""
    out = []
    for tr in ([track] if track else TRACKS):
        rs = ranked(tr, rows(db, tr))
        if not rs:
            continue
        metric = "nAUC30 [95% CI]" if tr == "gennbv" else "view eff. [95% CI]"
        out.append(f"== {tr} ==")
        out.append(ceiling_status(tr))
        out.append(f"{'#':>4} {'name':24s} {'kind':4s} {'sensor':10s} {'eps':>4} {metric:>22} {'solved':>7} "
                   f"{'steps':>6} {'AUC30':>6} {'cov@5':>6} {'chamfer':>8} {'row':>4}")
        for r in rs:
            tag = "base" if r["is_baseline"] else "sub"
            sensor = row_sensor(r) or "-"
            if r["rank"]:
                iv = r["interval"]
                fmt = "{:.1f}" if tr == "gennbv" else "{:.3f}"
                score = f"{fmt.format(iv['value'])} [{fmt.format(iv['lo'])},{fmt.format(iv['hi'])}]"
                rank = f"{'=' if r['tied'] else ''}{r['rank']}"
            else:
                score, rank = f"(protocol {r['protocol_version']})", "-"
            cov5 = f"{100 * r['coverage_5']:5.1f}%" if r.get("coverage_5") is not None else "   n/a"
            out.append(f"{rank:>4} {r['name'][:24]:24s} {tag:4s} {sensor:10s} {r['episodes']:>4} {score:>22} "
                       f"{100 * r['solved_ratio']:6.1f}% {r['mean_steps']:6.1f} {100 * r['auc_30']:5.1f}% {cov5} "
                       f"{r['chamfer']:8.2f} {r['id']:>4}")
    return "\n".join(out) if out else "(no rows yet)"
