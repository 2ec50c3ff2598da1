"""The ``scanrl`` command: run the non-learned baselines on a house."""
from __future__ import annotations

import argparse
import sys


def _env_from_args(ns):
    from scanrl.config import EnvConfig, single_house_config
    from scanrl.env import ScanEnv

    if ns.setup == "single":
        cfg = single_house_config(levels=ns.levels, azimuth_step_deg=ns.azimuth_step,
                                  action_space=ns.action_space, max_steps=ns.max_steps,
                                  terminal_coverage=ns.terminal / 100, max_distance=ns.max_distance)
    else:
        cfg = EnvConfig(action_space=ns.action_space, azimuth_step_deg=ns.azimuth_step,
                        distance_levels=(100.0, 125.0, 150.0)[:ns.levels], max_steps=ns.max_steps,
                        terminal_coverage=ns.terminal / 100, max_distance=ns.max_distance)
    return ScanEnv(house=ns.house, data_dir=ns.data_dir, config=cfg)


def _cmd_baseline(ns) -> int:
    from scanrl.baselines import run_episode

    env = _env_from_args(ns)
    results = []
    for name in ns.names:
        r = run_episode(env, name, seed=ns.seed)
        results.append(r)
        curve = " ".join(f"{100 * c:.1f}" for c in r.coverage)
        print(f"{name:8s} {r.house}: steps {r.steps:3d}  distance {r.distance:7.1f} units  "
              f"final coverage {100 * r.final_coverage:5.1f}%  solved {r.solved}\n  coverage per step (%): {curve}")
    if ns.plot:
        from scanrl.plots import plot_episodes

        plot_episodes(results, env.target, ns.plot, title=f"{env.target.name}: {', '.join(ns.names)}")
        print(f"plot -> {ns.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from scanrl.baselines import BASELINES

    p = argparse.ArgumentParser(prog="scanrl", description="Scan-RL next-best-view environment.")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("baseline", help="run baselines on a house and print steps, distance and coverage")
    b.add_argument("names", nargs="+", choices=BASELINES, metavar="NAME", help=f"one or more of: {', '.join(BASELINES)}")
    b.add_argument("--house", default="BAT6_SETA_HOUSE44")
    b.add_argument("--data-dir", default=None, help="a generated dataset (default: build the house in memory)")
    b.add_argument("--setup", choices=("single", "multi"), default="single",
                   help="single-house elevations 20/45/70 or multi-house 10/45/80 (default single)")
    b.add_argument("--levels", type=int, choices=(2, 3), default=3, help="distance levels")
    b.add_argument("--azimuth-step", type=float, default=45.0, help="degrees (45 or 22.5)")
    b.add_argument("--action-space", choices=("discrete", "continuous"), default="discrete")
    b.add_argument("--max-distance", type=float, default=150.0, help="continuous: farthest distance")
    b.add_argument("--max-steps", type=int, default=50)
    b.add_argument("--terminal", type=float, default=96.0, help="terminal coverage in percent")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--plot", default=None, help="PNG: coverage curves and camera paths")
    b.set_defaults(func=_cmd_baseline)
    return p


def main(argv=None) -> int:
    ns = build_parser().parse_args(argv)
    try:
        return ns.func(ns)
    except (ValueError, FileNotFoundError) as exc:
        print(f"scanrl {ns.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
