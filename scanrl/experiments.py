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

import dataclasses
import json
from pathlib import Path

import numpy as np

from houses3k.core.atomic import write_csv, write_text
from scanrl.plots import save_figure

EXPERIMENTS = ("table1", "table2", "curves", "figure1", "bunny", "all")
EVAL_STEPS = 50

#: the paper's numbers (Table 1 and Table 2): setup -> (steps Circ1, Circ2, Circ3, Scan-RL), distance
PAPER = {
    "single_2lv_45": ((23, 12, 8, 7), (1087, 663, 511, 410)),
    "single_2lv_22_5": ((44, 23, 13, 12), (1163, 702, 493, 417)),
    "single_3lv_45": ((24, 13, 9, 8), (1098, 688, 521, 435)),
    "single_3lv_22_5": ((43, 24, 18, 15), (1082, 727, 641, 533)),
    "single_continuous_125": ((23, 12, 8, 7), None),
    "single_continuous_150": ((24, 13, 9, 7), None),
}
LABELS = {
    "single_2lv_45": "2 levels, 45 deg", "single_2lv_22_5": "2 levels, 22.5 deg",
    "single_3lv_45": "3 levels, 45 deg", "single_3lv_22_5": "3 levels, 22.5 deg",
    "single_continuous_125": "continuous, max distance 125", "single_continuous_150": "continuous, max distance 150",
    "bunny": "Stanford Bunny, 22.5 deg",
}
TABLE1 = ("single_2lv_45", "single_2lv_22_5", "single_3lv_45", "single_3lv_22_5")
TABLE2 = ("single_continuous_125", "single_continuous_150")


def _trained(setup: str, runs: str | Path, seed: int, episodes: int | None, **overrides):
    from scanrl.agents.runconfig import load_config
    from scanrl.agents.train import train

    cfg = load_config(setup, seed=seed, name=f"{setup}_s{seed}", episodes=episodes, **overrides)
    return cfg, train(cfg, out=runs)


def _eval_env(cfg):
    from scanrl.agents.train import make_env

    return make_env(dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, max_steps=EVAL_STEPS)))


def _table_rows(setups, runs, seeds: int, episodes: int | None) -> list[dict]:
    from scanrl.agents.evaluate import evaluate
    from scanrl.agents.policy_file import SB3Policy
    from scanrl.baselines import run_episode

    rows = []
    for setup in setups:
        for circ in ("circ1", "circ2", "circ3"):
            from scanrl.agents.runconfig import load_config

            env = _eval_env(load_config(setup))
            r = run_episode(env, circ, max_steps=EVAL_STEPS)
            rows.append({"setup": setup, "policy": circ, "seed": "", "steps": r.steps, "distance": round(r.distance, 1),
                         "final_coverage": round(100 * r.final_coverage, 2), "solved": int(r.solved),
                         "train_wall_s": "", "train_env_steps": "", "train_steps_per_s": ""})
        if setup in TABLE1:
            from scanrl.bounds import fewest_steps

            b = fewest_steps(_eval_env(load_config(setup)), max_steps=EVAL_STEPS)
            rows.append({"setup": setup, "policy": "fewest", "seed": "", "steps": b.steps if b.steps else "",
                         "distance": "", "final_coverage": round(100 * b.replayed_coverage, 2),
                         "solved": int(b.steps is not None), "train_wall_s": "", "train_env_steps": "",
                         "train_steps_per_s": "", "best_one_shorter": round(100 * b.best_short, 2)})
        for seed in range(seeds):
            cfg, run = _trained(setup, runs, seed, episodes)
            env = _eval_env(cfg)
            (r,) = evaluate(SB3Policy(run.best_policy), env, episodes=1, max_steps=EVAL_STEPS)
            ep = _episodes(run.run_dir)
            wall = float(ep[-1]["wall_s"]) if ep else float("nan")
            total = int(ep[-1]["timesteps"]) if ep else 0
            rows.append({"setup": setup, "policy": "scanrl", "seed": seed, "steps": r.steps,
                         "distance": round(r.distance, 1), "final_coverage": round(100 * r.final_coverage, 2),
                         "solved": int(r.solved), "train_wall_s": round(wall, 1), "train_env_steps": total,
                         "train_steps_per_s": round(total / wall, 1) if wall else ""})
    return rows


def _episodes(run_dir: Path) -> list[dict]:
    from scanrl.agents.train import read_episodes

    return read_episodes(Path(run_dir) / "episodes.csv")


def _markdown(rows: list[dict], setups, title: str, with_distance: bool) -> str:
    lines = [f"# {title}", "", "Steps (and distance covered, in units) to the terminal coverage of 96%, greedy "
             f"evaluation, limit {EVAL_STEPS} steps; the paper's numbers in brackets. A run that does not reach "
             "96% shows its final coverage.", ""]
    fewest = any(r["policy"] == "fewest" for r in rows)
    if fewest:
        lines += ["'Fewest' is the fewest steps any discrete policy needs, by a beam search over action sequences "
                  "(scanrl.bounds), with the best coverage one step shorter; the sequence it found, replayed, "
                  "gives the coverage shown.", ""]
    head = "| setup | Circ 1 | Circ 2 | Circ 3 | Scan-RL | Scan-RL training |" + (" fewest possible |" if fewest else "")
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
            extra = (f" {f[0]['steps']} ({f[0]['final_coverage']}%; best in {f[0]['steps'] - 1}: "
                     f"{f[0]['best_one_shorter']}%) |" if f and f[0]["steps"] else " - |")
        lines.append(f"| {LABELS[setup]} | " + " | ".join(cells) + f" | {train} |" + extra)
    return "\n".join(lines) + "\n"


def table(which: str, out: Path, runs, seeds: int, episodes: int | None) -> Path:
    setups = TABLE1 if which == "table1" else TABLE2
    rows = _table_rows(setups, runs, seeds, episodes)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    rows = [{k: r.get(k, "") for k in keys} for r in rows]
    write_csv(out / f"{which}.csv", rows)
    title = ("Table 1: single house, discrete actions" if which == "table1"
             else "Table 2: single house, continuous actions")
    md = _markdown(rows, setups, title, with_distance=True)
    write_text(out / f"{which}.md", md)
    print(md)
    return out / f"{which}.md"


def curves(out: Path, runs, seeds: int) -> Path:
    """Fig. 5: cumulative reward per episode of every trained setup, one panel each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    setups = [s for s in TABLE1 + TABLE2 + ("bunny",) if any(_episodes(Path(runs) / f"{s}_s{k}") for k in range(seeds))]
    if not setups:
        raise FileNotFoundError(f"no training runs under {runs}: run `scanrl experiment table1` first")
    cols = 3
    fig, axes = plt.subplots((len(setups) + cols - 1) // cols, cols, figsize=(5 * cols, 3.4 * ((len(setups) + cols - 1) // cols)),
                             squeeze=False)
    for ax, setup in zip(axes.flat, setups):
        for k in range(seeds):
            ep = _episodes(Path(runs) / f"{setup}_s{k}")
            if not ep:
                continue
            r = np.array([float(e["reward"]) for e in ep])
            ax.plot(np.arange(1, len(r) + 1), r, lw=0.6, alpha=0.4, color=f"C{k}")
            w = min(20, len(r))
            ax.plot(np.arange(w, len(r) + 1), np.convolve(r, np.ones(w) / w, mode="valid"), lw=1.6, color=f"C{k}",
                    label=f"seed {k} (mean of {w})")
        ax.set_title(LABELS[setup], fontsize=10)
        ax.set_xlabel("episode")
        ax.set_ylabel("cumulative reward")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    for ax in list(axes.flat)[len(setups):]:
        ax.axis("off")
    fig.suptitle("Scan-RL training: cumulative reward per episode")
    fig.tight_layout()
    path = save_figure(fig, out / "training_curves.png", dpi=100)
    return path


def figure1(out: Path, runs, episodes: int | None, setup: str = "single_3lv_45") -> Path:
    """Fig. 1: Circ 2's and Scan-RL's camera paths, final coverage and reconstructions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from houses3k.render.camera import orbit_position
    from scanrl.agents.evaluate import policy_callable
    from scanrl.agents.policy_file import SB3Policy
    from scanrl.baselines import run_episode

    cfg, run = _trained(setup, runs, 0, episodes)
    env = _eval_env(cfg)
    panels = []
    for name, pol in (("Circ 2", "circ2"), ("Scan-RL", policy_callable(SB3Policy(run.best_policy)))):
        r = run_episode(env, pol, max_steps=EVAL_STEPS)
        panels.append((name, r, env.reconstruction_points()))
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
    path = save_figure(fig, out / "figure1_paths.png", dpi=100)
    return path


def best_reachable_coverage(env) -> float:
    """Coverage after fusing every view of the discrete pose grid: the most any policy reaches."""
    from scanrl.poses import Pose

    cfg = env.cfg
    env.reset(seed=0)
    for el in cfg.elevation_levels_deg:
        for d in cfg.distance_levels:
            for az in np.arange(0.0, 360.0, cfg.azimuth_step_deg):
                env.pose = Pose(float(az), float(el), float(d))
                depth, m = env.fusable_depth()
                c = env.depth_camera
                env.grid.integrate(depth, m, c.fx, c.fy, c.cx, c.cy)
    return float(env.grid.tracked_coverage)


def bunny(out: Path, runs, episodes: int | None, goal: float = 0.90) -> Path:
    """Fig. 7: pick the depth range whose best reachable coverage is nearest ``goal``, train
    on the bunny with the terminal coverage a little below it, and plot coverage per step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scanrl.agents.evaluate import policy_callable
    from scanrl.agents.policy_file import SB3Policy
    from scanrl.agents.runconfig import load_config
    from scanrl.agents.train import make_env
    from scanrl.baselines import run_episode

    base = load_config("bunny")
    probe_path = out / "bunny_depth_range.json"
    if probe_path.exists():
        probe = json.loads(probe_path.read_text())
    else:
        probe = {}
        for md in (40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0):
            env = make_env(dataclasses.replace(base, env=dataclasses.replace(
                base.env, tsdf=dataclasses.replace(base.env.tsdf, max_depth=md))))
            probe[str(md)] = best_reachable_coverage(env)
            print(f"bunny: max depth {md:.0f} units -> best reachable coverage {100 * probe[str(md)]:.1f}%")
        write_text(probe_path, json.dumps(probe, indent=1))
    max_depth = float(min(probe, key=lambda k: abs(probe[k] - goal)))
    best = probe[str(max_depth)] if str(max_depth) in probe else probe[f"{max_depth}"]
    terminal = round(best - 0.04, 3)
    env_cfg = dataclasses.replace(base.env, terminal_coverage=terminal,
                                  tsdf=dataclasses.replace(base.env.tsdf, max_depth=max_depth))
    cfg, run = _trained("bunny", runs, 0, episodes, env=env_cfg)
    # the curves run the full length: no early stop at the terminal coverage
    ev = make_env(dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, terminal_coverage=1.0, max_steps=30)))
    results = [run_episode(ev, pol, max_steps=30) for pol in
               (policy_callable(SB3Policy(run.best_policy), "Scan-RL"), "infogain", "circ1", "circ2")]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r in results:
        ax.plot(range(len(r.coverage)), 100 * np.asarray(r.coverage), "-o", ms=3,
                label=f"{r.policy}: {100 * r.final_coverage:.1f}% after {r.steps} steps")
    ax.axhline(100 * best, color="grey", ls=":", lw=1, label=f"best reachable {100 * best:.1f}%")
    ax.axhline(100 * terminal, color="grey", ls="--", lw=0.8, label=f"training terminal {100 * terminal:.1f}%")
    ax.set_xlabel("step")
    ax.set_ylabel("surface coverage (%)")
    ax.set_title(f"Stanford Bunny, 22.5 deg, depth range {max_depth:.0f} units")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path = save_figure(fig, out / "bunny_coverage.png", dpi=110)
    rows = [{"policy": r.policy, "coverage_per_step": " ".join(f"{100 * c:.2f}" for c in r.coverage)} for r in results]
    write_csv(out / "bunny_coverage.csv", rows)
    return path


def run(name: str, out: str | Path = "results", runs: str | Path = "results/runs", episodes: int | None = None,
        seeds: int = 1) -> None:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = ("table1", "table2", "figure1", "bunny", "curves") if name == "all" else (name,)
    for which in todo:
        if which in ("table1", "table2"):
            path = table(which, out, runs, seeds, episodes)
        elif which == "curves":
            path = curves(out, runs, seeds)
        elif which == "figure1":
            path = figure1(out, runs, episodes)
        elif which == "bunny":
            path = bunny(out, runs, episodes)
        else:
            raise ValueError(f"unknown experiment {which!r} (known: {', '.join(EXPERIMENTS)})")
        print(f"{which} -> {path}")
