"""The leaderboard page (``benchmark leaderboard --html FILE``, and ``GET /`` of ``benchmark
serve``), no external assets: a table per track in rank order (:mod:`benchmark.leaderboard.ranking`:
view efficiency, or normalized AUC@30 on gennbv, with 95% intervals, ties marked, the probability
of beating the next row), the declared training budgets, rows scored on part of a track marked
"k of N houses", rows of an earlier protocol listed apart and unranked, baselines marked, the
queue's counts when served, and per track one embedded PNG: the mean coverage curves, the
intervals and the performance profile. Click a header to sort. Every name is escaped: shown as
text, never as markup."""
from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

from benchmark.leaderboard.db import rows
from benchmark.leaderboard.ranking import ranked, row_sensor
from benchmark.protocol import PROTOCOL_VERSION
from benchmark.scoring.ceilings import ceiling_status
from benchmark.tracks import TRACKS, track_size
from groundwork.atomic import write_text

COLUMN = {"rank": ("#", "{}"), "name": ("name", "{}"), "sensor": ("sensor", "{}"), "solved_ratio": ("solved", "{:.1%}"),
          "mean_steps": ("mean steps", "{:.1f}"), "mean_distance": ("distance (units)", "{:.0f}"),
          "auc_30": ("AUC 30", "{:.1%}"), "final_coverage_30": ("coverage @30", "{:.1%}"),
          "chamfer": ("Chamfer (units)", "{:.2f}"), "chamfer_m": ("Chamfer (m)", "{:.3f}"),
          "episodes": ("houses", "{}"), "submitted_at": ("submitted", "{}"), "id": ("row", "{}"),
          "view_efficiency": ("view efficiency, mean [95% CI]", "{:.3f}"),
          "normalized_auc_30": ("normalized AUC@30, mean [95% CI]", "{:.1f}"),
          "iqm": ("IQM [95% CI]", "{}"), "p_better_than_next": ("P(> next)", "{:.2f}"),
          "coverage_5": ("cov. @5", "{:.1%}"), "coverage_10": ("cov. @10", "{:.1%}"),
          "budget": ("training (declared)", "{}"), "protocol_version": ("protocol", "{}")}
EARLY_STOP = ("rank", "name", "sensor", "view_efficiency", "iqm", "p_better_than_next", "solved_ratio", "mean_steps",
              "coverage_5", "coverage_10", "auc_30", "chamfer_m", "budget", "episodes", "submitted_at", "id")
NO_EARLY_STOP = ("rank", "name", "sensor", "normalized_auc_30", "iqm", "p_better_than_next", "auc_30", "coverage_5",
                 "coverage_10", "final_coverage_30", "chamfer_m", "budget", "episodes", "submitted_at", "id")
#: The columns of rows scored under an earlier protocol: listed, not ranked.
EARLIER = ("name", "protocol_version", "solved_ratio", "mean_steps", "auc_30", "final_coverage_30", "chamfer",
           "episodes", "submitted_at", "id")
RANKING = ("Ranked by the mean over the track's houses, with its 95% stratified-bootstrap interval over "
           "geometries (strata: batches). Rows whose intervals overlap are marked tied. P(better than next): "
           "the chance that the row beats the next on a geometry.")
TRACK_NOTES = {"gennbv": "30 steps without early stop: ranked by normalized AUC@30 (0: the random policy, "
                         "100: the house's ceiling, the best running area a beam search found).",
               "hidden": "Houses generated from a dataset seed only the operator holds: nobody can train on "
                         "them. Ranked by view efficiency.",
               "outside": "Shapes that are not houses (of a shapes seed only the operator holds) and the "
                          "Stanford Bunny, never trained on: ranked by view efficiency against each one's ceiling.",
               "geometry": "Test houses of the geometry split (unseen geometries): ranked by view efficiency, "
                           "solved x fewest / max(fewest, steps), against each house's ceiling (the fewest "
                           "steps any discrete policy needs).",
               "random": "Test houses of the random split: ranked by view efficiency against each house's "
                         "ceiling."}


def _budget(r: dict) -> str:
    parts = []
    if r.get("env_steps") is not None:
        parts.append(f"{int(r['env_steps']):,} env steps")
    if r.get("train_wall_s") is not None:
        parts.append(f"{float(r['train_wall_s']) / 3600:.1f} h")
    if r.get("hardware"):
        parts.append(str(r["hardware"]))
    return ", ".join(parts) if parts else ("n/a (baseline)" if r.get("is_baseline") else "not declared")


SCRIPT = """
document.querySelectorAll('table.lb').forEach(function (t) {
  t.querySelectorAll('th').forEach(function (th, col) {
    th.addEventListener('click', function () {
      var body = t.tBodies[0], asc = th.dataset.asc !== '1';
      var rs = Array.prototype.slice.call(body.rows);
      rs.sort(function (a, b) {
        var x = a.cells[col].dataset.v, y = b.cells[col].dataset.v;
        var nx = parseFloat(x), ny = parseFloat(y);
        var c = (isNaN(nx) || isNaN(ny)) ? x.localeCompare(y) : nx - ny;
        return asc ? c : -c;
      });
      rs.forEach(function (r) { body.appendChild(r); });
      t.querySelectorAll('th').forEach(function (h) { h.dataset.asc = ''; });
      th.dataset.asc = asc ? '1' : '0';
    });
  });
});
"""

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; }
table.lb { border-collapse: collapse; margin-bottom: 1em; }
table.lb th, table.lb td { border: 1px solid #ccc; padding: 4px 8px; text-align: right; }
table.lb td { white-space: nowrap; }
table.lb td.name, table.lb th.name { text-align: left; white-space: normal; }
table.lb th { background: #f0f0f0; cursor: pointer; }
tr.baseline { background: #f7f3e3; font-style: italic; }
table.earlier { color: #666; }
.tag { font-size: 0.8em; color: #8a6d00; margin-left: 0.4em; }
"""


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode()


def _label(r: dict) -> str:
    # a submitted name is text: "$" would start matplotlib's mathtext
    rank = f"{r['rank']}. " if r.get("rank") else ""
    return f"{rank}{r['name']}".replace("$", r"\$") + (" (baseline)" if r["is_baseline"] else "")


def _plots(track_rows: list[dict], track: str) -> str:
    """The track's figures as one embedded PNG: the mean coverage curves; for ranked rows, the
    ranking metric's mean and IQM with their intervals; and the performance profile (share of
    houses scoring at least tau), the ceiling's at 1 (100 for normalized AUC)."""
    # matplotlib: loaded only to draw a figure. A Figure of its own, not pyplot's: the service
    # renders pages on several threads, and pyplot's figure registry is one global
    import numpy as np
    from matplotlib.figure import Figure

    now = [r for r in track_rows if r.get("rank")]
    fig = Figure(figsize=(16 if now else 6.5, 3.8))
    axes = fig.subplots(1, 3 if now else 1, squeeze=False)
    ax = axes[0][0]
    for r in track_rows:
        c = json.loads(r["curve"])
        ax.plot(range(len(c)), [100 * x for x in c], ls="--" if r["is_baseline"] else "-", label=_label(r))
    ax.set_xlabel("step")
    ax.set_ylabel("mean surface coverage (%)")
    ax.set_title(f"{track} track: coverage")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    if now:
        metric = now[0]["metric"]
        name = "view efficiency" if metric == "view_efficiency" else "normalized AUC@30"
        top = 1.0 if metric == "view_efficiency" else 100.0
        ax = axes[0][1]
        y = np.arange(len(now))[::-1]
        for yi, r in zip(y, now, strict=True):
            iv, q = r["interval"], r["iqm"]
            ax.errorbar(iv["value"], yi + 0.12, xerr=[[iv["value"] - iv["lo"]], [iv["hi"] - iv["value"]]],
                        fmt="o", color="tab:blue", capsize=3)
            ax.errorbar(q["value"], yi - 0.12, xerr=[[q["value"] - q["lo"]], [q["hi"] - q["value"]]],
                        fmt="s", color="tab:orange", capsize=3)
        ax.axvline(top, color="k", lw=0.8, ls=":")
        ax.set_yticks(y, [_label(r) + (" (tied)" if r["tied"] else "") for r in now], fontsize=7)
        ax.set_xlabel(f"{name} (95% CI); the ceiling at {top:g}")
        ax.set_title("ranking: mean (circle), IQM (square), 95% CI", fontsize=10)
        ax.set_ylim(-0.6, len(now) - 0.4)
        ax.grid(alpha=0.3, axis="x")
        ax = axes[0][2]
        taus = np.linspace(0.0, top, 101)
        for r in now:
            v = np.asarray(list(r["stats"]["houses"].values()), dtype=np.float64)
            ax.plot(taus, [(v >= t).mean() for t in taus], ls="--" if r["is_baseline"] else "-", label=_label(r))
        ax.axvline(top, color="k", lw=0.8, ls=":")
        ax.set_xlabel(f"tau ({name})")
        ax.set_ylabel("share of houses >= tau")
        ax.set_title("performance profile")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return _png(fig)


def _cell(k: str, r: dict, total: int) -> tuple[str, str]:
    """(sort value, HTML text) of column ``k`` of row ``r``."""
    if k in ("view_efficiency", "normalized_auc_30") and r.get("interval"):
        iv, fmt = r["interval"], COLUMN[k][1]
        return str(iv["value"]), html.escape(f"{fmt.format(iv['value'])} [{fmt.format(iv['lo'])}, "
                                              f"{fmt.format(iv['hi'])}]") + (" <span class='tag'>tied</span>"
                                                                            if r["tied"] else "")
    if k == "iqm" and r.get("iqm"):
        q, fmt = r["iqm"], COLUMN[r["metric"]][1]
        return str(q["value"]), html.escape(f"{fmt.format(q['value'])} [{fmt.format(q['lo'])}, {fmt.format(q['hi'])}]")
    if k == "budget":
        text = _budget(r)
        return text, html.escape(text)
    if k == "sensor":
        text = row_sensor(r) or "none (a baseline)"
        return text, html.escape(text)
    v = r.get(k)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "", "n/a"   # e.g. the Chamfer distance of an empty reconstruction, the last row's P
    text = html.escape(COLUMN[k][1].format(v))
    if k == "name" and r["is_baseline"]:
        text += "<span class='tag'>baseline</span>"
    if k == "episodes" and v < total:
        text = html.escape(f"{v} of {total} houses")
    return str(v), text


def _table(track: str, rs: list[dict], cols: tuple[str, ...], total: int, cls: str = "lb") -> str:
    head = "".join(f"<th class='{'name' if k == 'name' else ''}' data-key='{k}'>{html.escape(COLUMN[k][0])}</th>"
                   for k in cols)
    out = [f"<table class='{cls}' data-track='{track}'><thead><tr>{head}</tr></thead><tbody>"]
    for r in rs:
        cells = []
        for k in cols:
            v, text = _cell(k, r, total)
            cells.append(f"<td class='{'name' if k == 'name' else ''}' data-v='{html.escape(v)}'>{text}</td>")
        kind = "baseline" if r["is_baseline"] else "submission"
        tied = " tied" if r.get("tied") else ""
        out.append(f"<tr class='{kind}{tied}' data-id='{r['id']}' data-rank='{r.get('rank') or ''}'>"
                   f"{''.join(cells)}</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def render_page(db: str | Path, counts: dict | None = None, board: str | None = None) -> str:
    """The page from the database as it is now; ``counts`` (queued, running) when served;
    ``board``: :func:`render_board`'s part, where the caller has it already."""
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>Houses3K Scan-RL leaderboard</title>",
             f"<style>{STYLE}</style></head><body><h1>Houses3K next-best-view leaderboard</h1>",
             f"<p>Protocol {PROTOCOL_VERSION}. {html.escape(RANKING)} Click a column header to sort. Baselines "
             "are marked and shaded.</p>"]
    if counts is not None:
        parts.append(f"<p class='queue'>Submissions queued: <b id='queued'>{int(counts.get('queued', 0))}</b>, "
                     f"being scored: <b id='running'>{int(counts.get('running', 0))}</b>.</p>")
    parts.append(render_board(db) if board is None else board)
    parts.append(f"<script>{SCRIPT}</script></body></html>")
    return "\n".join(parts)


def render_board(db: str | Path) -> str:
    """The tracks' part of the page (tables and figures): what depends on the results table alone."""
    return "\n".join(render_track(db, track) for track in TRACKS)


def render_track(db: str | Path, track: str) -> str:
    """One track's part of the page: its heading, tables and figures, from its rows alone."""
    rs = ranked(track, rows(db, track))
    parts = [f"<h2 id='track-{track}'>{track} track</h2><p class='note'>{html.escape(TRACK_NOTES[track])}</p>",
             f"<p class='note ceiling'>{html.escape(ceiling_status(track))}</p>"]
    if not rs:
        return "\n".join([*parts, "<p>No rows yet.</p>"])
    total = track_size(track)
    now = [r for r in rs if r["rank"]]
    earlier = [r for r in rs if not r["rank"]]
    if now:
        parts.append(_table(track, now, NO_EARLY_STOP if track == "gennbv" else EARLY_STOP, total))
    else:
        parts.append(f"<p>No rows scored under protocol {PROTOCOL_VERSION} yet.</p>")
    if earlier:
        parts.append(f"<p class='note'>Scored under an earlier protocol: listed, not ranked (submit the file "
                     f"again to rank it).</p>{_table(track, earlier, EARLIER, total, 'lb earlier')}")
    parts.append(f"<img alt='coverage curves, ranking and performance profile, {track} track' "
                 f"src='data:image/png;base64,{_plots(rs, track)}'>")
    return "\n".join(parts)


def write_html(db: str | Path, out: str | Path) -> Path:
    out = Path(out)
    write_text(out, render_page(db))
    return out
