"""What each experiment computes: table rows, training curves, camera paths and reconstructions,
the bunny's depth-range probe and coverage curves. Nothing here draws or formats; see
:mod:`scanrl.experiments.draw`."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from groundwork.atomic import write_text
from scanrl.agents.evaluate import evaluate, policy_callable
from scanrl.agents.policy_file import SB3Policy
from scanrl.agents.runconfig import load_config
from scanrl.agents.train import make_env
from scanrl.baselines import run_episode
from scanrl.bounds import fewest_steps
from scanrl.experiments.setups import (
    TABLE1,
    TABLE2,
    episodes,
    eval_env,
    trained,
)
from scanrl.limits import CURVE_STEPS, EVAL_STEPS
from scanrl.poses import Pose


def table_rows(setups, runs, seeds: int, n_episodes: int | None) -> list[dict]:
    """One row per setup and player: Circ 1/2/3, the fewest possible steps (Table 1), and Scan-RL
    for each training seed, with its training time."""
    rows = []
    for setup in setups:
        for circ in ("circ1", "circ2", "circ3"):
            env = eval_env(load_config(setup))
            r = run_episode(env, circ, max_steps=EVAL_STEPS)
            rows.append({"setup": setup, "policy": circ, "seed": "", "steps": r.steps, "distance": round(r.distance, 1),
                         "final_coverage": round(100 * r.final_coverage, 2), "solved": int(r.solved),
                         "train_wall_s": "", "train_env_steps": "", "train_steps_per_s": ""})
        if setup in TABLE1:
            b = fewest_steps(eval_env(load_config(setup)), max_steps=EVAL_STEPS)
            rows.append({"setup": setup, "policy": "fewest", "seed": "", "steps": b.steps if b.steps else "",
                         "distance": "", "final_coverage": round(100 * b.replayed_coverage, 2),
                         "solved": int(b.steps is not None), "train_wall_s": "", "train_env_steps": "",
                         "train_steps_per_s": "", "best_one_shorter": round(100 * b.best_short, 2)})
        for seed in range(seeds):
            cfg, run = trained(setup, runs, seed, n_episodes)
            env = eval_env(cfg)
            (r,) = evaluate(SB3Policy(run.best_policy), env, episodes=1, max_steps=EVAL_STEPS)
            ep = episodes(run.run_dir)
            wall = float(ep[-1]["wall_s"]) if ep else float("nan")
            total = int(ep[-1]["timesteps"]) if ep else 0
            rows.append({"setup": setup, "policy": "scanrl", "seed": seed, "steps": r.steps,
                         "distance": round(r.distance, 1), "final_coverage": round(100 * r.final_coverage, 2),
                         "solved": int(r.solved), "train_wall_s": round(wall, 1), "train_env_steps": total,
                         "train_steps_per_s": round(total / wall, 1) if wall else ""})
    return rows


def reward_series(runs, seeds: int) -> dict[str, list[np.ndarray]]:
    """Fig. 5's data: per trained setup, the cumulative reward of each episode, one array per seed
    (an empty array for a seed not trained)."""
    series = {}
    for setup in TABLE1 + TABLE2 + ("bunny",):
        per_seed = [np.array([float(e["reward"]) for e in episodes(Path(runs) / f"{setup}_s{k}")])
                    for k in range(seeds)]
        if any(len(r) for r in per_seed):
            series[setup] = per_seed
    if not series:
        raise FileNotFoundError(f"no training runs under {runs}: run `scanrl experiment table1` first")
    return series


def path_panels(runs, n_episodes: int | None, setup: str):
    """Fig. 1's data: the setup's config, its env, and for Circ 2 and Scan-RL the episode and the
    reconstruction's surface points."""
    cfg, run = trained(setup, runs, 0, n_episodes)
    env = eval_env(cfg)
    panels = []
    for name, pol in (("Circ 2", "circ2"), ("Scan-RL", policy_callable(SB3Policy(run.best_policy)))):
        r = run_episode(env, pol, max_steps=EVAL_STEPS)
        panels.append((name, r, env.reconstruction_points()))
    return cfg, env, panels


def best_reachable_coverage(env) -> float:
    """Coverage after fusing every view of the discrete pose grid: the most any policy reaches."""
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


def bunny_study(out: Path, runs, n_episodes: int | None, goal: float = 0.90) -> dict:
    """Fig. 7's data: the depth range whose best reachable coverage is nearest ``goal`` (probed once,
    kept in ``OUT/bunny_depth_range.json``), a run trained on the bunny with the terminal coverage a
    little below it, and 30-step coverage curves of Scan-RL, the information-gain planner and Circ."""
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
    cfg, run = trained("bunny", runs, 0, n_episodes, env=env_cfg)
    # the curves run the full length: no early stop at the terminal coverage
    ev = make_env(dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, terminal_coverage=1.0,
                                                                   max_steps=CURVE_STEPS)))
    results = [run_episode(ev, pol, max_steps=CURVE_STEPS) for pol in
               (policy_callable(SB3Policy(run.best_policy), "Scan-RL"), "infogain", "circ1", "circ2")]
    return {"results": results, "best": best, "terminal": terminal, "max_depth": max_depth}
