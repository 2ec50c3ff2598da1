"""How each experiment is drawn: the Markdown tables and the matplotlib figures, from the data that
:mod:`scanrl.experiments.compute` returns."""
from __future__ import annotations

import numpy as np

from houses3k.render.camera import orbit_position
from scanrl.experiments.setups import LABELS, PAPER
from scanrl.limits import EVAL_STEPS


def _pyplot():
    """matplotlib on its file backend, loaded only to draw: the package's other users never need it."""
    # matplotlib: loaded only to draw a figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def markdown(rows: list[dict], setups, title: str, with_distance: bool) -> str:
    lines = [f"# {title}", "", "Steps (and distance covered, in units) to the terminal coverage of 96%, greedy "
             f"evaluation, limit {EVAL_STEPS} steps; the paper's numbers in brackets. A run that does not reach "
             "96% shows its final coverage.", ""]
    fewest = any(r["policy"] == "fewest" for r in rows)
    if fewest:
        lines += ["'Fewest' is the fewest steps any discrete policy needs, by a beam search over action sequences "
                  "(scanrl.bounds), with the best coverage one step shorter; the sequence it found, replayed, "
                  "gives the coverage shown.", ""]
    head = "| setup | Circ 1 | Circ 2 | Circ 3 | Scan-RL | Scan-RL training |" + (
        " fewest possible |" if fewest else ""
    )
    lines += [head, "|---|---|---|---|---|---|" + ("---|" if fewest else "")]
    for setup in setups:
        paper_steps, paper_dist = PAPER.get(setup, ((None,) * 4, None))
        cells = []
        for k, pol in enumerate(("circ1", "circ2", "circ3", "scanrl")):
            rs = [r for r in rows if r["setup"] == setup and r["policy"] == pol]
            if not rs:
                cells.append("-")
                continue
            parts = []
            for r in rs:
                s = f"{r['steps']}" if r["solved"] else f"unsolved ({r['final_coverage']}% in {r['steps']})"
                if with_distance:
                    s += f" / {r['distance']:.0f}"
                parts.append(s)
            ref = f"[{paper_steps[k]}" + (f" / {paper_dist[k]}" if with_distance and paper_dist else "") + "]"
            cells.append(", ".join(parts) + f" {ref}")
        tr = [r for r in rows if r["setup"] == setup and r["policy"] == "scanrl"]
        train = ", ".join(f"{float(r['train_wall_s']) / 60:.1f} min, {r['train_steps_per_s']} steps/s" for r in tr)
        extra = ""
        if fewest:
            f = [r for r in rows if r["setup"] == setup and r["policy"] == "fewest"]
            extra = (
                f" {f[0]['steps']} ({f[0]['final_coverage']}%; best in {f[0]['steps'] - 1}: "
                f"{f[0]['best_one_shorter']}%) |"
                if f and f[0]["steps"]
                else " - |"
            )
        lines.append(f"| {LABELS[setup]} | " + " | ".join(cells) + f" | {train} |" + extra)
    return "\n".join(lines) + "\n"


def draw_curves(series: dict[str, list[np.ndarray]]):
    """Fig. 5: cumulative reward per episode of every trained setup, one panel each."""
    plt = _pyplot()
    setups = list(series)
    cols = 3
    fig, axes = plt.subplots(
        (len(setups) + cols - 1) // cols,
        cols,
        figsize=(5 * cols, 3.4 * ((len(setups) + cols - 1) // cols)),
        squeeze=False,
    )
    for ax, setup in zip(axes.flat, setups, strict=False):
        for k, r in enumerate(series[setup]):
            if not len(r):
                continue
            ax.plot(np.arange(1, len(r) + 1), r, lw=0.6, alpha=0.4, color=f"C{k}")
            w = min(20, len(r))
            ax.plot(
                np.arange(w, len(r) + 1),
                np.convolve(r, np.ones(w) / w, mode="valid"),
                lw=1.6,
                color=f"C{k}",
                label=f"seed {k} (mean of {w})",
            )
        ax.set_title(LABELS[setup], fontsize=10)
        ax.set_xlabel("episode")
        ax.set_ylabel("cumulative reward")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    for ax in list(axes.flat)[len(setups) :]:
        ax.axis("off")
    fig.suptitle("Scan-RL training: cumulative reward per episode")
    fig.tight_layout()
    return fig


def draw_paths(cfg, env, panels, setup: str):
    """Fig. 1: the camera paths (start *) and TSDF reconstructions of Circ 2 and Scan-RL."""
    plt = _pyplot()
    fig = plt.figure(figsize=(13, 9))
    g = env.target.gt_points[::4]
    for k, (name, r, pts) in enumerate(panels):
        ax = fig.add_subplot(2, 2, 1 + k, projection="3d")
        ax.scatter(g[:, 0], g[:, 1], g[:, 2], s=0.3, c="0.6", alpha=0.4)
        p = np.asarray(r.path)
        xyz = orbit_position(p[:, 0], p[:, 1], p[:, 2])
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], "-o", ms=4, color="C1" if k == 0 else "C0")
        ax.scatter(*xyz[0], marker="*", s=120, c="k")
        ax.set_title(f"{name}: {r.steps} steps, {r.distance:.0f} units, coverage {100 * r.final_coverage:.1f}%")
        ax.set_box_aspect((1, 1, 0.6))
        ax2 = fig.add_subplot(2, 2, 3 + k, projection="3d")
        sub = pts[:: max(1, len(pts) // 20000)]
        ax2.scatter(sub[:, 0], sub[:, 1], sub[:, 2], s=0.2, c=sub[:, 2], cmap="viridis")
        ax2.view_init(elev=25, azim=-60)
        ax2.set_title(f"{name}: TSDF reconstruction ({len(pts):,} surface voxels)")
        ax2.set_box_aspect((1, 1, 0.6))
    fig.suptitle(f"{cfg.house}, {LABELS[setup]}: camera paths (start *) and reconstructions")
    fig.tight_layout()
    return fig


def draw_bunny(study: dict):
    """Fig. 7: coverage per step on the bunny, beside the best reachable and the training terminal."""
    plt = _pyplot()
    best, terminal = study["best"], study["terminal"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r in study["results"]:
        ax.plot(
            range(len(r.coverage)),
            100 * np.asarray(r.coverage),
            "-o",
            ms=3,
            label=f"{r.policy}: {100 * r.final_coverage:.1f}% after {r.steps} steps",
        )
    ax.axhline(100 * best, color="grey", ls=":", lw=1, label=f"best reachable {100 * best:.1f}%")
    ax.axhline(100 * terminal, color="grey", ls="--", lw=0.8, label=f"training terminal {100 * terminal:.1f}%")
    ax.set_xlabel("step")
    ax.set_ylabel("surface coverage (%)")
    ax.set_title(f"Stanford Bunny, 22.5 deg, depth range {study['max_depth']:.0f} units")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig
