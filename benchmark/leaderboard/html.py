"""``benchmark leaderboard --html FILE``: one static page, no server and no external assets:
a table per track (click a header to sort by it), baselines marked, and the mean coverage
curve of every row of the track as an embedded PNG."""
from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

from benchmark.leaderboard.db import rows
from benchmark.tracks import TRACKS
from houses3k.core.atomic import write_text

COLUMNS = (("id", "#", "{}"), ("name", "name", "{}"), ("solved_ratio", "solved", "{:.1%}"),
           ("mean_steps", "mean steps", "{:.1f}"), ("mean_distance", "distance (units)", "{:.0f}"),
           ("auc_30", "AUC 30", "{:.1%}"), ("final_coverage_30", "coverage @30", "{:.1%}"),
           ("chamfer", "Chamfer (units)", "{:.2f}"), ("chamfer_m", "Chamfer (m)", "{:.3f}"),
           ("episodes", "episodes", "{}"), ("submitted_at", "submitted", "{}"))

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
table.lb td.name, table.lb th.name { text-align: left; }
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
                label=f"#{r['id']} {r['name']}" + (" (baseline)" if r["is_baseline"] else ""))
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


def write_html(db: str | Path, out: str | Path) -> Path:
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>Houses3K Scan-RL leaderboard</title>",
             f"<style>{STYLE}</style></head><body><h1>Houses3K next-best-view leaderboard</h1>",
             "<p>Click a column header to sort. Baselines are marked and shaded.</p>"]
    for track in TRACKS:
        rs = rows(db, track)
        parts.append(f"<h2 id='track-{track}'>{track} track</h2>")
        if not rs:
            parts.append("<p>No rows yet.</p>")
            continue
        head = "".join(
            f"<th class='{'name' if k == 'name' else ''}'>{html.escape(label)}</th>" for k, label, _ in COLUMNS
        )
        parts.append(f"<table class='lb' data-track='{track}'><thead><tr>{head}</tr></thead><tbody>")
        for r in rs:
            cells = []
            for k, _, fmt in COLUMNS:
                v = r[k]
                text = html.escape(fmt.format(v)) if v is not None else ""
                if k == "name" and r["is_baseline"]:
                    text += "<span class='tag'>baseline</span>"
                cells.append(f"<td class='{'name' if k == 'name' else ''}' data-v='{html.escape(str(v))}'>{text}</td>")
            cls = "baseline" if r["is_baseline"] else "submission"
            parts.append(f"<tr class='{cls}' data-id='{r['id']}'>{''.join(cells)}</tr>")
        parts.append("</tbody></table>")
        parts.append(f"<img alt='coverage curves, {track} track' src='data:image/png;base64,{_curve_png(rs, track)}'>")
    parts.append(f"<script>{SCRIPT}</script></body></html>")
    out = Path(out)
    write_text(out, "\n".join(parts))
    return out
