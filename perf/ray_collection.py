"""Collection on Ray actors: env steps per second of :class:`scanrl.vector.RayScanVecEnv` at 1, 2
and 4 actors, against the sharded vector env over this machine's processes (the reference,
measured in the same run), on a local Ray instance with a CPU per core.

    python perf/ray_collection.py [--envs 8] [--steps 400] [--actors 1,2,4]

On one machine Ray only adds its hops; it pays where the actors' nodes add cores.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from groundwork.machine import cpu_model
from scanrl.config import EnvConfig
from scanrl.vector import RayScanVecEnv, ShardedScanVecEnv

HOUSE = "BAT6_SETA_HOUSE44"


def rate(venv, n_envs: int, steps: int) -> float:
    """Env steps per second of random actions, after a warm-up of 20 steps."""
    rng = np.random.Generator(np.random.PCG64(0))
    venv.reset(seed=0)
    for _ in range(20):
        venv.step(rng.integers(0, 6, n_envs))
    rounds = max(1, steps // n_envs)
    t = time.perf_counter()
    for _ in range(rounds):
        venv.step(rng.integers(0, 6, n_envs))
    out = rounds * n_envs / (time.perf_counter() - t)
    venv.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=400, help="env steps timed per setting")
    ap.add_argument("--actors", default="1,2,4", help="actor counts, comma-separated")
    args = ap.parse_args()
    import ray

    cfg = EnvConfig(keep_frames=False)
    kw = dict(house=HOUSE, config=cfg, autoreset_mode="same_step")
    ref = rate(ShardedScanVecEnv(args.envs, **kw), args.envs, args.steps)
    cores = os.cpu_count() or 1
    ray.init(num_cpus=max(cores, *map(int, args.actors.split(","))), include_dashboard=False, log_to_driver=False)
    print(f"CPU: {cpu_model()}, {cores} cores; {args.envs} envs on {HOUSE}")
    print(f"sharded over this machine's processes (the reference): {ref:7.1f} env steps/s")
    for n in map(int, args.actors.split(",")):
        got = rate(RayScanVecEnv(args.envs, actors=n, **kw), args.envs, args.steps)
        print(f"Ray, {n} actor(s)                                    : {got:7.1f} env steps/s ({got / ref:.2f}x)")
    ray.shutdown()


if __name__ == "__main__":
    main()
