"""Table 3 as Markdown, CSV and a PNG of solved ratios, from the per-batch result files.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from benchmark.protocol import Protocol
from benchmark.published import GENNBV, TABLE3, TABLE3_COLUMNS, cell_ratio
from benchmark.scoring.against_ceilings import interval_text, scored_stats
from benchmark.scoring.ceilings import CeilingError
from groundwork.atomic import write_csv, write_text
from houses3k.model.ids import BATCHES
from scanrl.plots import save_figure


def solved_cell(doc: dict | None, part: str, player: str) -> str:
    if doc is None:
        return "-"
    s = doc["results"][f"{part}/{player}"]["summary"]
    return f"{round(s['solved_ratio'] * s['episodes'])}/{s['episodes']}"


def table3(out: Path, budget: str) -> tuple[Path, Path, Path]:
    """Table 3 from the batch files under ``out``: Markdown with the paper's numbers in
    brackets, a CSV, and a PNG of solved ratios per batch."""
    docs = {}
    for split in ("random", "geometry"):
        for b in BATCHES:
            p = out / split / f"batch_{b:02d}.json"
            if p.exists():
                d = json.loads(p.read_text())
                if d["budget"] == budget:
                    docs[split, b] = d
    cols = [(s, part, pl) for s in ("random", "geometry") for part in ("train", "test") for pl in ("scanrl", "circ27")]
    lines = [f"# Table 3: solved houses per batch (budget `{budget}`)", "",
             "Solved = terminal coverage within 50 steps (96%; 87% for batches 8 and 10 on the random split and "
             "7, 8 and 10 on the geometry split). Scan-RL greedy; Circ = the 27-step circular path. Our count "
             "first, the paper's in brackets. Train columns evaluate the budget's sample of train houses.", "",
             "| batch | " + " | ".join(f"{s} {part} {'Scan-RL' if pl == 'scanrl' else 'Circ'}" for s, part, pl in cols)
             + " | train min |", "|" + "---|" * (len(cols) + 2)]
    rows = []
    for b in BATCHES:
        cells, row = [], {"batch": b}
        for s, part, pl in cols:
            c = solved_cell(docs.get((s, b)), part, pl)
            cells.append(f"{c} [{TABLE3[b][TABLE3_COLUMNS[s, part, pl]]}]")
            row[f"{s}_{part}_{pl}"] = c
            row[f"paper_{s}_{part}_{pl}"] = TABLE3[b][TABLE3_COLUMNS[s, part, pl]]
        mins = " / ".join(
            f"{docs[s, b]['train_wall_s'] / 60:.1f}" if (s, b) in docs else "-" for s in ("random", "geometry")
        )
        rows.append(row)
        lines.append(f"| {b} | " + " | ".join(cells) + f" | {mins} |")
    md = out / f"table3_{budget}.md"
    write_text(md, "\n".join(lines) + "\n")
    cp = out / f"table3_{budget}.csv"
    write_csv(cp, rows)
    png = _plot(docs, out / f"table3_{budget}.png", budget)
    return md, cp, png


def _plot(docs: dict, path: Path, budget: str) -> Path:
    # matplotlib: loaded only to draw a figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    x = np.asarray(BATCHES)
    for ax, split in zip(axes, ("random", "geometry"), strict=False):
        for k, (part, pl, style) in enumerate(
            (("train", "scanrl", "C0"), ("train", "circ27", "C1"), ("test", "scanrl", "C2"), ("test", "circ27", "C3"))
        ):
            vals = [
                docs[split, b]["results"][f"{part}/{pl}"]["summary"]["solved_ratio"] if (split, b) in docs else np.nan
                for b in x
            ]
            ax.bar(
                x + (k - 1.5) * 0.2,
                vals,
                0.2,
                color=style,
                label=f"{'Scan-RL' if pl == 'scanrl' else 'Circ (27 steps)'}, {part}",
            )
            paper = [cell_ratio(TABLE3[b][TABLE3_COLUMNS[split, part, pl]]) for b in x]
            ax.scatter(x + (k - 1.5) * 0.2, paper, marker="_", s=60, color="black", linewidths=1.5, zorder=3,
                       label="the paper's count" if k == 0 else None)
        ax.set_title(f"{split} split")
        ax.set_xlabel("batch")
        ax.set_xticks(x)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("solved ratio")
    axes[0].set_ylim(0, 1.05)
    handles, labels = axes[1].get_legend_handles_labels()
    # below the plots: inside, it covered the last batches' bars
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=len(labels), frameon=False)
    fig.suptitle(f"Houses solved within 50 steps (budget {budget}); black ticks: Peralta et al.'s Table 3")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save_figure(fig, path, dpi=100)
    return path


def gennbv_markdown(results: dict[str, dict], n_houses: int, protocol: Protocol) -> str:
    """The GenNBV protocol's table: per method (label -> its result document) AUC, final coverage
    and Chamfer distance, GenNBV's published numbers in brackets, and the published-only rows."""
    lines = [
        "# GenNBV protocol on our Houses3K",
        "",
        f"Batch 12, set A, houses 1-{n_houses}; {protocol.gennbv_steps} steps, no early stop. AUC = mean coverage "
        "after steps 1-30; accuracy = symmetric Chamfer distance between the TSDF surface voxels and the GT "
        "points, in scene units (the paper's cm) and in metres. GenNBV's published numbers in brackets.",
        "",
    ]
    datasets = sorted({(d["dataset_version"]["generator_version"], d["dataset_version"]["dataset_hash"])
                       for d in results.values() if "dataset_version" in d})
    if datasets:
        lines += ["Dataset " + ", ".join(f"{v} (`{h[:16]}...`)" for v, h in datasets) + ".", ""]
    lines += [
        "| method | AUC (%) | final coverage (%) | Chamfer (units) | Chamfer (m) | normalized AUC@30 [95% CI] |",
        "|---|---|---|---|---|---|",
    ]
    for label, doc in results.items():
        s = doc["summary"]
        pub = GENNBV.get(label.split(" (")[0])
        def ref(i: int, pub=pub) -> str:
            return f" [{pub[i]}]" if pub else ""

        lines.append(
            f"| {label} | {100 * s['auc_30']:.1f}{ref(0)} | {100 * s['final_coverage_30']:.1f}{ref(1)} | "
            f"{s['chamfer']:.2f}{ref(2)} | {s['chamfer_m']:.3f} | {_normalized_auc_cell(doc)} |"
        )
    for name, pub in GENNBV.items():
        if name not in results and name not in ("uniform hemisphere",):
            lines.append(f"| {name} (published only) | [{pub[0]}] | [{pub[1]}] | [{pub[2]}] | - | - |")
    lines += ["", "Normalized AUC@30 (since protocol 2): 0 is the random policy's AUC on each house, 100 the best AUC "
                  "the ceiling's beam search replayed there (`benchmark/ceilings/gennbv.json`); the mean with its 95% "
                  "stratified-bootstrap interval over the houses' geometries."]
    return "\n".join(lines) + "\n"


def _normalized_auc_cell(doc: dict) -> str:
    """A method's normalized AUC@30 with its interval, '-' where the gennbv track has no ceilings
    for the dataset (or the document keeps no episodes)."""
    try:
        stats = scored_stats(doc["episodes"], "gennbv")[1]
    except (CeilingError, KeyError):
        return "-"
    return interval_text(stats["metrics"]["normalized_auc_30"]["mean"], digits=1)
