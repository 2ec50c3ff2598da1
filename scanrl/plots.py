"""Figures: coverage per step and the camera path around the target."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from groundwork.atomic import atomic_path
from houses3k.render.camera import orbit_position


def save_figure(fig, path: str | Path, dpi: int = 100) -> Path:
    """Write a matplotlib figure as PNG atomically (no half-written picture) and close it."""
    # matplotlib: loaded only to draw a figure
    import matplotlib.pyplot as plt

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path


def plot_episodes(results, target, out: str | Path, title: str = "") -> Path:
    """Coverage-per-step curves of ``results`` (EpisodeResult) and their camera paths around
    ``target``'s ground-truth points (seen from above), side by side, as one PNG."""
    # matplotlib: loaded only to draw a figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 5))
    ax1 = fig.add_subplot(1, 2, 1)
    for r in results:
        ax1.plot(range(len(r.coverage)), 100 * np.asarray(r.coverage), marker="o", ms=3,
                 label=f"{r.policy}: {100 * r.final_coverage:.1f}% in {r.steps} steps, {r.distance:.0f} units")
    ax1.axhline(96, color="grey", lw=0.8, ls="--")
    ax1.set_xlabel("step")
    ax1.set_ylabel("surface coverage (%)")
    ax1.set_ylim(0, 100)
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="lower right")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    g = target.gt_points[:: max(1, len(target.gt_points) // 3000)]
    ax2.scatter(g[:, 0], g[:, 1], g[:, 2], s=0.5, c="0.5", alpha=0.5)
    for r in results:
        p = np.asarray(r.path)
        xyz = orbit_position(p[:, 0], p[:, 1], p[:, 2])
        ax2.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], marker="o", ms=3, label=r.policy)
        ax2.scatter(*xyz[0], marker="*", s=80, c="k")
    ax2.set_xlabel("x (units)")
    ax2.set_ylabel("y (units)")
    ax2.set_zlabel("z (units)")
    ax2.legend(fontsize=8)
    fig.suptitle(title or target.name)
    fig.tight_layout()
    return save_figure(fig, out, dpi=110)
