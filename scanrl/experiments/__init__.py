"""``scanrl experiment NAME``: the paper's single-house and bunny experiments, on our houses.

- ``table1``: the four discrete setups (2/3 distance levels x 45/22.5 degrees) on
  BAT6_SETA_HOUSE44: Circ 1/2/3 and Scan-RL (DQN), steps and distance to 96% coverage.
- ``table2``: continuous, max distance 125 and 150: Circ 1/2/3 and Scan-RL (DDPG).
- ``curves``: cumulative reward per training episode of every setup (Fig. 5).
- ``figure1``: the camera paths of Circ 2 and Scan-RL with their coverage and reconstructions.
- ``bunny``: the Stanford Bunny with the depth range set so the best reachable coverage is
  about 90%; coverage per step of Scan-RL, the information-gain planner and Circ (Fig. 7).

Training runs go to ``RUNS/NAME_sSEED`` and are reused (and resumed) by later experiments.
Policies are evaluated greedily from the fixed start pose, so one episode per trained seed.
Outputs: Markdown + CSV tables and PNG figures under ``OUT``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from groundwork.atomic import write_csv, write_text
from scanrl.experiments import compute, draw
from scanrl.experiments.setups import TABLE1, TABLE2
from scanrl.plots import save_figure


def table(which: str, out: Path, runs, seeds: int, episodes: int | None) -> Path:
    """Table 1 or 2: CSV and Markdown under ``out``."""
    setups = TABLE1 if which == "table1" else TABLE2
    rows = compute.table_rows(setups, runs, seeds, episodes)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    rows = [{k: r.get(k, "") for k in keys} for r in rows]
    write_csv(out / f"{which}.csv", rows)
    title = ("Table 1: single house, discrete actions" if which == "table1"
             else "Table 2: single house, continuous actions")
    md = draw.markdown(rows, setups, title, with_distance=True)
    write_text(out / f"{which}.md", md)
    print(md)
    return out / f"{which}.md"


def curves(out: Path, runs, seeds: int, episodes: int | None) -> Path:
    return save_figure(draw.draw_curves(compute.reward_series(runs, seeds)), out / "training_curves.png", dpi=100)


def figure1(out: Path, runs, seeds: int, episodes: int | None, setup: str = "single_3lv_45") -> Path:
    cfg, env, panels = compute.path_panels(runs, episodes, setup)
    return save_figure(draw.draw_paths(cfg, env, panels, setup), out / "figure1_paths.png", dpi=100)


def bunny(out: Path, runs, seeds: int, episodes: int | None) -> Path:
    study = compute.bunny_study(out, runs, episodes)
    path = save_figure(draw.draw_bunny(study), out / "bunny_coverage.png", dpi=110)
    rows = [{"policy": r.policy, "coverage_per_step": " ".join(f"{100 * c:.2f}" for c in r.coverage)}
            for r in study["results"]]
    write_csv(out / "bunny_coverage.csv", rows)
    return path


#: each experiment: (out, runs, seeds, episodes) -> the file it wrote
REGISTRY: dict[str, Callable[..., Path]] = {
    "table1": lambda out, runs, seeds, episodes: table("table1", out, runs, seeds, episodes),
    "table2": lambda out, runs, seeds, episodes: table("table2", out, runs, seeds, episodes),
    "figure1": figure1,
    "bunny": bunny,
    "curves": curves,   # last in "all": it draws the runs the others trained
}
EXPERIMENTS = (*REGISTRY, "all")


def run(name: str, out: str | Path = "results", runs: str | Path = "results/runs", episodes: int | None = None,
        seeds: int = 1) -> None:
    """Run experiment ``name`` (or ``all`` of them, in :data:`REGISTRY` order)."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for which in (REGISTRY if name == "all" else (name,)):
        path = REGISTRY[which](out, runs, seeds, episodes)
        print(f"{which} -> {path}")
