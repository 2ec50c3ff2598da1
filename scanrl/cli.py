"""The ``scanrl`` command: baselines, training, evaluation, ONNX export and the paper's experiments."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from groundwork.command import Subcommand, add_subcommands, command_parser, run_command
from houses3k.model.ids import DEFAULT_HOUSE
from houses3k.release import version_details
from scanrl.limits import EVAL_STEPS

# Each subcommand imports what it runs when it runs: `--help` and the light commands start
# without loading the generator, the QC, torch or the env.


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


def _cmd_train(ns) -> int:
    from scanrl.agents.runconfig import load_config
    from scanrl.agents.train import train

    cfg = load_config(ns.config, episodes=ns.episodes, seed=ns.seed, name=ns.name, extractor=ns.extractor,
                      n_envs=ns.n_envs, processes=ns.processes)
    r = train(cfg, out=ns.out, progress=not ns.quiet, max_env_steps=ns.env_steps)
    print(f"{cfg.name}: {r.episodes} episodes, {r.timesteps} env steps; this run {r.wall_s:.0f} s "
          f"({r.steps_per_s:.1f} env steps/s); policy -> {r.policy}")
    return 0


def _eval_env(ns, policy):
    """The env a policy is scored in: ``--config``; else the env on its card (``NAME.json``
    beside ``NAME.onnx``), or its run's ``config.toml`` beside a ``.zip``; else, only with
    ``--default-env``, the bundled single-house config of its action space."""
    from pathlib import Path

    from scanrl.agents.policy_card import read_card
    from scanrl.agents.runconfig import load_config
    from scanrl.agents.train import make_env
    from scanrl.config import EnvConfig

    config, env_of_card = ns.config, None
    default = "single_3lv_45" if policy.spec.kind == "discrete" else "single_continuous_150"
    if config is None:
        beside = Path(ns.policy).parent / "config.toml"
        card = read_card(ns.policy) if Path(ns.policy).suffix == ".onnx" else None
        if card is not None:
            where = f"{Path(ns.policy).with_suffix('.json')} env"
            config, env_of_card = default, EnvConfig.from_dict(card["env"], where)
        elif Path(ns.policy).suffix == ".zip" and beside.exists():
            config = beside
        elif ns.default_env:
            config = default
        else:
            raise ValueError(f"{ns.policy}: no card beside it ({Path(ns.policy).with_suffix('.json').name}, written by "
                             "scanrl export) to say which env it drives: pass --config CONFIG, or --default-env to "
                             f"score it in the bundled {default} env")
    cfg = load_config(config)
    if env_of_card is not None:
        cfg.env = env_of_card
    if ns.house:
        cfg.house, cfg.houses, cfg.target_mesh = ns.house, (), ""
    if ns.data_dir:
        cfg.data_dir = ns.data_dir
    return make_env(cfg)


def _cmd_eval(ns) -> int:
    from scanrl.agents.evaluate import evaluate
    from scanrl.agents.policy_file import load_policy

    policy = load_policy(ns.policy)
    env = _eval_env(ns, policy)
    results = evaluate(policy, env, episodes=ns.episodes, max_steps=ns.max_steps, seed=ns.seed)
    for i, r in enumerate(results):
        print(f"episode {i}: {r.house} steps {r.steps:3d}  distance {r.distance:7.1f} units  "
              f"final coverage {100 * r.final_coverage:5.1f}%  solved {r.solved}")
    solved = [r for r in results if r.solved]
    print(f"solved {len(solved)}/{len(results)}; mean steps {np.mean([r.steps for r in results]):.1f}, "
          f"mean distance {np.mean([r.distance for r in results]):.1f} units")
    return 0


def _cmd_export(ns) -> int:
    from scanrl.agents.onnx_export import export_onnx

    if ns.no_card and ns.env:
        raise ValueError("--env CONFIG says what the card holds; --no-card writes none: give one of them")
    diff = export_onnx(ns.policy, ns.onnx, card=not ns.no_card, env_config=ns.env)
    print(f"{ns.onnx}: written; onnxruntime matches torch (max |diff| {diff:.2e}, same greedy actions)")
    if not ns.no_card:
        from scanrl.agents.policy_card import card_path

        print(f"{card_path(ns.onnx)}: its card (the env it drives, its training run, the versions)")
    return 0


def _own_views(plan) -> str:
    """What of a topped-up plan was the planner's own: its views and their coverage."""
    if plan.planner_views is None or plan.planner_views == len(plan.poses):
        return ""
    return (f"; the planner's own {plan.planner_views} views: {100 * plan.planner_coverage:.1f}%, then "
            f"{len(plan.poses) - plan.planner_views} for overlap")


def _verify_plan(plan, out) -> None:
    import json

    from groundwork.atomic import write_text
    from scanrl.verify import plot_verify, verify

    res = verify(plan)
    plot_verify(res, plan, out / "verify.png")
    keep = {k: v for k, v in res.items() if k not in ("aligned_points", "planned_positions")}
    write_text(out / "verify.json", json.dumps(keep, indent=1, default=float) + "\n")
    print(f"verify: {res['registered_views']} of {res['views']} views registered by SfM, camera error "
          f"{100 * res['camera_error']:.2f}% of the distance, SfM coverage {100 * res['sfm_coverage']:.1f}% against "
          f"{100 * res['fused_coverage']:.1f}% fused ({res['texture']} texture) -> {out / 'verify.json'}")


#: ``scanrl plan``'s exit status when the plan is written but misses its coverage goal (2 is a
#: refused input, as for every command).
PLAN_MISSED = 3


def _cmd_plan(ns) -> int:
    import time

    from scanrl.flight import Origin
    from scanrl.plan import parse_camera, plan_mesh, warn_if_not_watertight, write_plan

    t0 = time.perf_counter()
    origin = Origin.parse(ns.origin) if ns.origin else None
    camera = parse_camera(ns.camera, ns.sensor)
    plan = plan_mesh(ns.mesh, policy=ns.policy, baseline=ns.baseline, units=ns.units, up=ns.up,
                     coverage=ns.coverage, max_views=ns.max_views, beam=ns.beam, default_env=ns.default_env,
                     overlap=ns.overlap, overlap_goal=ns.overlap_goal, camera=camera, max_angle_deg=ns.max_angle)
    warn_if_not_watertight(plan)
    out = write_plan(plan, ns.out, origin=origin)
    f = plan.frame
    print(f"{plan.mesh.name}: {len(plan.poses)} views ({plan.planner}), coverage {100 * plan.coverage[-1]:.1f}% "
          f"of the reachable surface (goal {100 * plan.goal:g}%: {'reached' if plan.solved else 'not reached'}; "
          f"{100 * plan.reachable_share:.1f}% of the surface is reachable, {100 * plan.final_coverage_all:.1f}% of "
          f"all of it covered; {100 * plan.overlap_share:.1f}% seen by {plan.overlap} views or more"
          f"{_own_views(plan)}); scale "
          f"{f.scale * f.m_per_unit:.4g} scene units per {f.units}; {time.perf_counter() - t0:.1f} s -> {out}")
    if ns.verify:
        _verify_plan(plan, out)
    if not plan.solved:
        print(f"scanrl plan: the goal was missed: {100 * plan.coverage[-1]:.1f}% of the reachable surface after "
              f"{len(plan.poses)} views, goal {100 * plan.goal:g}% (the plan is written; raise --max-views or "
              "lower --coverage)", file=sys.stderr)
        return PLAN_MISSED
    return 0


def _cmd_experiment(ns) -> int:
    from scanrl import experiments

    experiments.run(ns.name, out=ns.out, runs=ns.runs, episodes=ns.episodes, seeds=ns.seeds)
    return 0


def _add_baseline(b) -> None:
    from scanrl.baselines import BASELINES

    b.add_argument(
        "names", nargs="+", choices=BASELINES, metavar="NAME", help=f"one or more of: {', '.join(BASELINES)}"
    )
    b.add_argument("--house", default=DEFAULT_HOUSE, help=f"house id (default: {DEFAULT_HOUSE})")
    b.add_argument("--data-dir", default=None, help="a generated dataset (default: build the house in memory)")
    b.add_argument(
        "--setup",
        choices=("single", "multi"),
        default="single",
        help="single-house elevations 20/45/70 or multi-house 10/45/80 (default single)",
    )
    b.add_argument("--levels", type=int, choices=(2, 3), default=3, help="distance levels (default: 3)")
    b.add_argument("--azimuth-step", type=float, default=45.0, help="degrees (45 or 22.5)")
    b.add_argument("--action-space", choices=("discrete", "continuous"), default="discrete")
    b.add_argument("--max-distance", type=float, default=150.0, help="continuous: farthest distance")
    b.add_argument("--max-steps", type=int, default=EVAL_STEPS, help="episode step limit")
    b.add_argument("--terminal", type=float, default=96.0, help="terminal coverage in percent")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--plot", default=None, help="PNG: coverage curves and camera paths")
    b.set_defaults(func=_cmd_baseline)


def _add_train(t) -> None:
    from scanrl.agents.runconfig import EXTRACTORS, bundled_configs

    t.add_argument("config", help=f"a TOML file or a bundled config: {', '.join(bundled_configs())}")
    t.add_argument("--out", default="results/runs",
                   help="runs directory (the run goes to OUT/NAME; default: results/runs)")
    t.add_argument("--name", default=None, help="run name (default: the config's)")
    t.add_argument("--episodes", type=int, default=None, help="override the config's episodes")
    t.add_argument("--seed", type=int, default=None, help="override the config's seed")
    t.add_argument("--extractor", choices=EXTRACTORS, default=None, help="override the feature extractor")
    t.add_argument("--n-envs", type=int, default=None, help="override the envs collected from together")
    t.add_argument("--processes", type=int, default=None,
                   help="override the processes the envs are sharded over (0: one per core)")
    t.add_argument("--env-steps", type=int, default=None,
                   help="also stop at this many env steps, all envs together (a budget that makes runs "
                        "comparable; the same budget again trains nothing, a larger one resumes)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_cmd_train)


def _add_eval(e) -> None:
    e.add_argument("policy")
    e.add_argument("--house", default=None, help="house id (default: the config's)")
    e.add_argument("--config", default=None, help="env config (default: the env on the card NAME.json beside "
                                                  "NAME.onnx, or the run's config.toml beside a .zip)")
    e.add_argument("--default-env", action="store_true",
                   help="score a policy that has no card in the bundled single-house env of its action space")
    e.add_argument("--data-dir", default=None, help="a generated dataset (default: build the house in memory)")
    e.add_argument("--episodes", type=int, default=1, help="episodes scored")
    e.add_argument("--max-steps", type=int, default=EVAL_STEPS, help="evaluation step limit (the paper's)")
    e.add_argument("--seed", type=int, default=0)
    e.set_defaults(func=_cmd_eval)


def _add_export(x) -> None:
    x.add_argument("policy", help="policy.zip written by scanrl train")
    x.add_argument("--onnx", required=True, help="output .onnx file (its card goes beside it, NAME.json)")
    x.add_argument("--env", default=None, metavar="CONFIG",
                   help="the training config (TOML) the policy was trained with, for its card: needed where the "
                        "policy is not in a scanrl train run directory (a plain stable-baselines3 model)")
    x.add_argument("--no-card", action="store_true", help="write no card (the ONNX alone cannot say its env)")
    x.set_defaults(func=_cmd_export)


def _add_plan(pl) -> None:
    from scanrl.plan import BASELINES as PLAN_BASELINES
    from scanrl.plan import UNITS_M, UP_TO_Z

    pl.add_argument("mesh", help="a mesh trimesh reads (OBJ, PLY, GLB/GLTF, STL, OFF)")
    who = pl.add_mutually_exclusive_group()
    who.add_argument("--policy", nargs="?", const="shipped", default=None, metavar="FILE",
                     help="plan with a learned policy instead of with the mesh: a policy file, or none for the "
                          "shipped generalist (for a building nobody has a model of; default: views chosen for "
                          "the mesh from a dense candidate set, ordered into a short flight)")
    who.add_argument("--baseline", choices=PLAN_BASELINES, default=None,
                     help="plan with a baseline instead: the 27-view circle, information gain, or the ceiling "
                          "(the fewest steps of the discrete env, by the exact search)")
    pl.add_argument("--units", choices=tuple(UNITS_M), default="m", help="the mesh's units")
    pl.add_argument("--up", choices=tuple(UP_TO_Z), default="z", help="the mesh's up axis")
    pl.add_argument("--coverage", type=float, default=0.96,
                    help="the coverage to reach, a fraction of the reachable surface (what some pose can cover)")
    pl.add_argument("--max-views", type=int, default=50, help="the most views planned")
    pl.add_argument("--overlap", type=int, default=3,
                    help="views each point should be seen by, for structure from motion (1: coverage alone); the "
                         "default planner plans for it, a policy's or a baseline's path is followed by views added "
                         "for it, every plan reports it")
    pl.add_argument("--overlap-goal", type=float, default=0.9,
                    help="the share of the reachable surface that --overlap views should see")
    pl.add_argument("--beam", type=int, default=300, help="--baseline ceiling: the beam search's width")
    pl.add_argument("--default-env", action="store_true",
                    help="plan with a policy that has no card in EnvConfig's default env")
    pl.add_argument("--max-angle", type=float, default=0.0, metavar="DEG",
                    help="the default planner: views inserted between any two the centre sees more than DEG apart, "
                         "for structure from motion (0: none)")
    pl.add_argument("--verify", action="store_true",
                    help="render the planned views of the textured mesh, run SfM (pycolmap) on them and report "
                         "registered views, camera error and SfM coverage (verify.json, verify.png)")
    cam = pl.add_mutually_exclusive_group()
    cam.add_argument("--camera", default=None, metavar="W,H,FX,FY,CX,CY",
                     help="the drone camera's intrinsics in pixels (default: the env's 160x120, 90 degrees across); "
                          "fusion and scoring use its field of view, COLMAP's cameras.txt the camera itself")
    cam.add_argument("--sensor", default=None, metavar="SENSOR_WIDTH_MM,FOCAL_MM,W,H",
                     help="the drone camera as a sensor width and focal length in mm and its resolution in pixels")
    pl.add_argument("--origin", default=None, metavar="LAT,LON,ALT",
                    help="the footprint centre's latitude and longitude (degrees, WGS84) and the base's altitude (m): "
                         "waypoints_enu.csv gets geodetic coordinates and litchi.csv is written")
    pl.add_argument("--out", required=True, help="a new folder for the path and its files")
    pl.set_defaults(func=_cmd_plan)


def _add_experiment(r) -> None:
    from scanrl.experiments import EXPERIMENTS

    r.add_argument("name", choices=EXPERIMENTS)
    r.add_argument("--out", default="results", help="results directory")
    r.add_argument("--runs", default="results/runs", help="training runs directory (trained once, reused)")
    r.add_argument("--episodes", type=int, default=None, help="override training episodes (default: the configs')")
    r.add_argument("--seeds", type=int, default=1, help="training seeds per setup")
    r.set_defaults(func=_cmd_experiment)


#: ``scanrl experiment``'s names, the registry's of :mod:`scanrl.experiments` (a test holds the two
#: together): named here, so that ``scanrl --help`` lists them without loading the experiments
EXPERIMENT_NAMES = ("table1", "table2", "figure1", "bunny", "curves", "all")

#: scanrl's subcommands, in the order ``scanrl --help`` lists them
SUBCOMMANDS = (
    Subcommand("baseline", "run baselines on a house and print steps, distance and coverage", _add_baseline),
    Subcommand("train", "train a DQN, PPO or DDPG agent from a config (resumable)", _add_train),
    Subcommand("eval", "evaluate a policy (.onnx or a scanrl .zip) greedily", _add_eval),
    Subcommand("export", "export a trained policy to ONNX, checked against torch", _add_export),
    Subcommand("plan", "a camera path for any mesh, written for survey and SfM tools", _add_plan),
    Subcommand("experiment", "the paper's experiments: " + ", ".join(EXPERIMENT_NAMES), _add_experiment),
)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``scanrl`` parser: every subcommand's options, or with ``argv`` only those of the one
    it names (:func:`groundwork.command.add_subcommands`)."""
    p, sub = command_parser("scanrl", "Scan-RL next-best-view environment.", version_details)
    add_subcommands(sub, SUBCOMMANDS, argv)
    return p


def main(argv=None) -> int:
    # PolicyFileError and config errors are ValueErrors
    return run_command("scanrl", build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
