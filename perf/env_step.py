"""Environment steps per second (observation render + depth + fusion + coverage), single env and
vectorised (in one process, and sharded over processes), against the paper-faithful
reference measured in the same run: re-fusing every depth frame of the episode from scratch at
every step (dense voxel projection), then coverage by KD-tree over the extracted surface points.

    python perf/env_step.py [--house ID] [--steps 600] [--envs 4] [--processes 0] [--ref-steps 8]

Each env first takes 20 steps: a fresh worker's first steps fault in its 200^3 grids' pages,
which is start-up, not stepping.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.recon.coverage import coverage_kdtree
from scanrl.recon.tsdf import refuse_all
from scanrl.vector.inprocess import ScanVecEnv
from scanrl.vector.sharded import ShardedScanVecEnv

HOUSE = "BAT6_SETA_HOUSE44"


def random_actions(n: int, seed: int = 0) -> np.ndarray:
    return np.random.Generator(np.random.PCG64(seed)).integers(0, 6, size=n)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--house", default=HOUSE, help="house id (default: the paper's single-house one)")
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--envs", type=int, default=4)
    ap.add_argument("--processes", type=int, default=0,
                    help="processes of the sharded vector env, this one included (0: one per core)")
    ap.add_argument("--ref-steps", type=int, default=8)
    args = ap.parse_args()
    cfg = EnvConfig(max_steps=10_000, terminal_coverage=1.0, keep_frames=False)

    env = ScanEnv(house=args.house, config=cfg)
    env.reset(seed=0)
    for a in random_actions(20, 1):          # warm-up: numba compile, caches
        env.step(int(a))
    env.reset(seed=0)
    acts = random_actions(args.steps)
    t = time.perf_counter()
    for a in acts:
        env.step(int(a))
    single = args.steps / (time.perf_counter() - t)

    def vector_rate(venv) -> float:
        venv.reset(seed=0)
        for k in range(20):                       # warm-up: page faults of fresh grids, caches
            venv.step(random_actions(args.envs, 2 + k))
        n_vec = max(1, args.steps // args.envs)
        t = time.perf_counter()
        for k in range(n_vec):
            venv.step(random_actions(args.envs, 100 + k))
        rate = n_vec * args.envs / (time.perf_counter() - t)
        venv.close()
        return rate

    vec = vector_rate(ScanVecEnv(args.envs, house=args.house, config=cfg))
    sharded_env = ShardedScanVecEnv(args.envs, processes=args.processes or None, house=args.house, config=cfg)
    shards = len(sharded_env._procs) + 1
    sharded = vector_rate(sharded_env)

    ref_env = ScanEnv(house=args.house, config=EnvConfig(max_steps=10_000, terminal_coverage=1.0, keep_frames=True))
    ref_env.reset(seed=0)
    c = ref_env.depth_camera
    intr = (c.fx, c.fy, c.cx, c.cy)
    t = time.perf_counter()
    for a in random_actions(args.ref_steps):
        ref_env.move(int(a))
        gray, depth = ref_env.view()      # the same render as the env's step
        ref_env.frames.append((depth, ref_env.camera_pose()))
        grid = refuse_all(ref_env.frames, ref_env.cfg.tsdf, intr, dense=True)
        coverage_kdtree(grid.surface_points(), ref_env.target.gt_points, ref_env.cfg.coverage_threshold)
    ref = args.ref_steps / (time.perf_counter() - t)

    print(f"house {args.house}; obs {cfg.image_size}x{cfg.image_size}, depth {cfg.depth_width}x{cfg.depth_height}, "
          f"TSDF {cfg.tsdf.dims}^3 voxels")
    print(f"reference, re-fuse all frames + KD-tree ({args.ref_steps}-step episode): {ref:8.2f} steps/s")
    print(f"incremental fusion, tracked coverage, 1 env                  : {single:8.1f} steps/s "
          f"({single / ref:.0f}x reference)")
    print(f"vectorised, {args.envs} envs, one process                            : {vec:8.1f} steps/s "
          f"({vec / ref:.0f}x reference, {vec / single:.2f}x single)")
    print(f"vectorised, {args.envs} envs over {shards} processes (this one included)    : {sharded:8.1f} steps/s "
          f"({sharded / ref:.0f}x reference, {sharded / single:.2f}x single)")



if __name__ == "__main__":
    main()
