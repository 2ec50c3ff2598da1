"""``benchmark study``: learning curves that choose the training defaults.

Each candidate (an algorithm with its collection settings) trains on the same fixed multi-house
set for the same wall time, keeping snapshots of its policy; every snapshot is then scored
greedily on held-out houses (unseen geometries of the geometry split), so each candidate gets a
curve of solved ratio and AUC@30 against wall time and env steps. Wall time is the axis that
decides: a candidate that learns more per env step but collects ten times slower loses.

Each finished candidate is one JSON file under ``OUT/`` (a rerun skips it; an unfinished one
resumes its training run); the curves are ``OUT/learning_curves.png`` and the table
``OUT/learning_curves.md``.
"""
from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path

from benchmark.protocol import Protocol
from benchmark.runs.batches import versions
from benchmark.runs.setups import SETUP_DIR, apply_setup, setup_table
from benchmark.scoring.evaluate import episode_means, evaluate_players
from benchmark.splits import load_split
from groundwork.atomic import atomic_path, write_text
from groundwork.machine import cpu_model
from scanrl.agents.runconfig import TrainConfig
from scanrl.agents.train import train
from scanrl.target_store import prepare

#: name -> the candidate's TrainConfig fields, from ``benchmark/configs/study.toml`` (its
#: comment says what each is), in the file's order.
CANDIDATES = setup_table("study")
STUDY_FILE = str(SETUP_DIR / "study.toml")


def study(out: str | Path = "results/study", minutes: float = 8.0, snapshots: int = 4, train_houses: int = 20,
          test_houses: int = 10, batch: int = 1, candidates: list[str] | None = None, workers: int = 0,
          progress: bool = True) -> Path:
    """Train every candidate for ``minutes`` on the first ``train_houses`` train houses of the
    geometry split's ``batch``, score ``snapshots`` snapshots each on the first ``test_houses``
    test houses; returns the table's path."""
    names = candidates or list(CANDIDATES)
    unknown = sorted(set(names) - set(CANDIDATES))
    if unknown:
        raise ValueError(f"unknown candidate(s) {', '.join(unknown)} (known: {', '.join(CANDIDATES)})")
    if minutes <= 0 or snapshots < 1:
        raise ValueError(f"minutes must be > 0 and snapshots >= 1, got {minutes} and {snapshots}")
    out = Path(out)
    protocol = Protocol()
    sp = load_split("geometry", batch)
    train_set, test_set = list(sp.train[:train_houses]), list(sp.test[:test_houses])
    env_eval = protocol.env_config("geometry", batch)
    prepare(train_set + test_set, env_eval, workers=workers, progress=progress)
    wall = 60.0 * minutes
    for name in names:
        doc_path = out / f"{name}.json"
        if doc_path.exists():
            continue
        base = TrainConfig(name=name, houses=tuple(train_set), episodes=10**6, checkpoint_every=50, keep_best=False,
                           env=replace(env_eval, max_steps=protocol.eval_steps))
        cfg = apply_setup(base, CANDIDATES[name], f"{STUDY_FILE} [{name}]")
        run = train(cfg, out=out / "runs", progress=progress, max_wall_s=wall, snapshot_every_s=wall / snapshots)
        with open(run.run_dir / "snapshots.csv", newline="") as fh:
            points = list(csv.DictReader(fh))
        players = [str(run.run_dir / p["path"]) for p in points]
        got = evaluate_players(players, test_set, env_eval, protocol, workers=workers, progress=progress,
                               desc=f"study {name}")
        curve = [{"wall_s": float(p["wall_s"]), "env_steps": int(p["timesteps"]),
                  "train_episodes": int(p["episodes"]), "eval": episode_means(got[player])}
                 for p, player in zip(points, players, strict=True)]
        doc = {"candidate": name, "config": CANDIDATES[name], **versions("geometry"), "batch": batch,
               "train_houses": train_set, "test_houses": test_set, "minutes": minutes, "cpu": cpu_model(),
               "curve": curve}
        write_text(doc_path, json.dumps(doc, indent=1) + "\n")
    docs = {name: json.loads((out / f"{name}.json").read_text()) for name in names}
    plot_curves(docs, out / "learning_curves.png")
    md = out / "learning_curves.md"
    write_text(md, curves_markdown(docs))
    return md


def curves_markdown(docs: dict[str, dict]) -> str:
    any_doc = next(iter(docs.values()))
    lines = [f"# Learning curves: geometry split, batch {any_doc['batch']}, {len(any_doc['train_houses'])} train "
             f"houses, {len(any_doc['test_houses'])} held-out houses, {any_doc['minutes']:g} min each "
             f"({any_doc['cpu']})", "",
             "| candidate | snapshot | wall (min) | env steps | train episodes | solved (held-out) | AUC@30 "
             "| steps (solved) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, doc in docs.items():
        for k, c in enumerate(doc["curve"], 1):
            e = c["eval"]
            steps = "-" if e["mean_steps_solved"] is None else f"{e['mean_steps_solved']:.1f}"
            lines.append(f"| {name} | {k} | {c['wall_s'] / 60:.1f} | {c['env_steps']} | {c['train_episodes']} | "
                         f"{e['solved_ratio']:.2f} | {100 * e['auc_30']:.1f} | {steps} |")
    return "\n".join(lines) + "\n"


def plot_curves(docs: dict[str, dict], path: Path) -> Path:
    """Solved ratio and AUC@30 on the held-out houses against wall time and env steps."""
    # matplotlib: loaded only where a figure is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex="col", constrained_layout=True)
    for name, doc in docs.items():
        c = doc["curve"]
        for row, key, label in ((0, "auc_30", "AUC@30 (%)"), (1, "solved_ratio", "solved ratio")):
            ys = [(100 if key == "auc_30" else 1) * p["eval"][key] for p in c]
            axes[row, 0].plot([p["wall_s"] / 60 for p in c], ys, marker="o", label=name)
            axes[row, 1].plot([p["env_steps"] for p in c], ys, marker="o", label=name)
            axes[row, 0].set_ylabel(label)
    axes[1, 0].set_xlabel("wall time (min)")
    axes[1, 1].set_xlabel("env steps")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    fig.suptitle("Held-out houses (unseen geometries), greedy policy snapshots")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
