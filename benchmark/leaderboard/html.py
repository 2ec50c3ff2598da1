"""The leaderboard page (``benchmark leaderboard --html FILE``, and ``GET /`` of ``benchmark
serve``), no external assets: a table per track, ranked by the track's own metric (solved ratio
then mean steps; on the gennbv track, which has no early stop, AUC@30 then coverage@30, shown
first), rows scored on part of a track marked "k of N houses", baselines marked, the queue's
counts when served, and the mean coverage curves as an embedded PNG. Click a header to sort.
Every name is escaped: shown as text, never as markup."""
from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

from benchmark.leaderboard.db import rows
from benchmark.tracks import TRACKS, track_size
from houses3k.core.atomic import write_text

COLUMN = {"rank": ("#", "{}"), "name": ("name", "{}"), "solved_ratio": ("solved", "{:.1%}"),
          "mean_steps": ("mean steps", "{:.1f}"), "mean_distance": ("distance (units)", "{:.0f}"),
          "auc_30": ("AUC 30", "{:.1%}"), "final_coverage_30": ("coverage @30", "{:.1%}"),
          "chamfer": ("Chamfer (units)", "{:.2f}"), "chamfer_m": ("Chamfer (m)", "{:.3f}"),
          "episodes": ("houses", "{}"), "submitted_at": ("submitted", "{}"), "id": ("row", "{}")}
EARLY_STOP = ("rank", "name", "solved_ratio", "mean_steps", "auc_30", "final_coverage_30", "mean_distance",
              "chamfer", "chamfer_m", "episodes", "submitted_at", "id")
NO_EARLY_STOP = ("rank", "name", "auc_30", "final_coverage_30", "chamfer", "chamfer_m", "mean_distance",
                 "episodes", "submitted_at", "id")
TRACK_NOTES = {"gennbv": "30 steps without early stop: ranked by AUC@30, then coverage@30.",
               "hidden": "Houses generated from a dataset seed only the operator holds: nobody can train on them.",
               "geometry": "Test houses of the geometry split (unseen geometries): ranked by solved ratio, then "
                           "mean steps.",
               "random": "Test houses of the random split: ranked by solved ratio, then mean steps."}


def ranked(track: str, track_rows: list[dict]) -> list[dict]:
    """The rows in rank order, each with its ``rank`` (1 = best)."""
    if track == "gennbv":
        key = lambda r: (-(r["auc_30"] or 0.0), -(r["final_coverage_30"] or 0.0), r["id"])  # noqa: E731
    else:
        key = lambda r: (-(r["solved_ratio"] or 0.0), r["mean_steps"] or 1e9, r["id"])  # noqa: E731
    return [{**r, "rank": k} for k, r in enumerate(sorted(track_rows, key=key), 1)]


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
.tag { font-size: 0.8em; color: #8a6d00; margin-left: 0.4em; }
"""


def _curve_png(track_rows: list[dict], track: str) -> str:
    # matplotlib: loaded only to draw a figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for r in track_rows:
        c = json.loads(r["curve"])
        ax.plot(range(len(c)), [100 * x for x in c], ls="--" if r["is_baseline"] else "-",
                # a submitted name is text: "$" would start matplotlib's mathtext
                label=f"{r['rank']}. {r['name']}".replace("$", r"\$") + (" (baseline)" if r["is_baseline"] else ""))
    ax.set_xlabel("step")
    ax.set_ylabel("mean surface coverage (%)")
    ax.set_title(f"{track} track")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def render_page(db: str | Path, counts: dict | None = None) -> str:
    """The page from the database as it is now; ``counts`` (queued, running) when served."""
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>Houses3K Scan-RL leaderboard</title>",
             f"<style>{STYLE}</style></head><body><h1>Houses3K next-best-view leaderboard</h1>",
             "<p>Click a column header to sort. Baselines are marked and shaded.</p>"]
    if counts is not None:
        parts.append(f"<p class='queue'>Submissions queued: <b id='queued'>{int(counts.get('queued', 0))}</b>, "
                     f"being scored: <b id='running'>{int(counts.get('running', 0))}</b>.</p>")
    for track in TRACKS:
        rs = ranked(track, rows(db, track))
        total = track_size(track)
        parts.append(f"<h2 id='track-{track}'>{track} track</h2><p class='note'>{html.escape(TRACK_NOTES[track])}</p>")
        if not rs:
            parts.append("<p>No rows yet.</p>")
            continue
        cols = NO_EARLY_STOP if track == "gennbv" else EARLY_STOP
        head = "".join(f"<th class='{'name' if k == 'name' else ''}' data-key='{k}'>{html.escape(COLUMN[k][0])}</th>"
                       for k in cols)
        parts.append(f"<table class='lb' data-track='{track}'><thead><tr>{head}</tr></thead><tbody>")
        for r in rs:
            cells = []
            for k in cols:
                v = r[k]
                if v is None or (isinstance(v, float) and not math.isfinite(v)):
                    text = "n/a"   # e.g. the Chamfer distance of an empty reconstruction
                else:
                    text = html.escape(COLUMN[k][1].format(v))
                if k == "name" and r["is_baseline"]:
                    text += "<span class='tag'>baseline</span>"
                if k == "episodes" and v is not None and v < total:
                    text = html.escape(f"{v} of {total} houses")
                cells.append(f"<td class='{'name' if k == 'name' else ''}' data-v='{html.escape(str(v))}'>{text}</td>")
            cls = "baseline" if r["is_baseline"] else "submission"
            parts.append(f"<tr class='{cls}' data-id='{r['id']}'>{''.join(cells)}</tr>")
        parts.append("</tbody></table>")
        parts.append(f"<img alt='coverage curves, {track} track' src='data:image/png;base64,{_curve_png(rs, track)}'>")
    parts.append(f"<script>{SCRIPT}</script></body></html>")
    return "\n".join(parts)


def write_html(db: str | Path, out: str | Path) -> Path:
    out = Path(out)
    write_text(out, render_page(db))
    return out
