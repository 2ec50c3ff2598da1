"""What each sensor costs an env step, as a ratio against the paper's grayscale frames measured in
the same run (one env, the same actions, the sensors taken in turn round after round so that a slow
spell of the machine falls on all of them).

    python perf/sensors.py [--house ID] [--steps 200] [--rounds 3]

A depth frame replaces the grayscale resize by the depth's; a seen map adds its drawing (a bincount
of the target's ground-truth points) to every step.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from groundwork.machine import cpu_model
from groundwork.seeding import rng_for
from scanrl.env import ScanEnv
from scanrl.sensors import SENSORS


def step_ms(env: ScanEnv, acts: np.ndarray) -> float:
    """Milliseconds a step over ``acts`` from a reset (resetting where an episode ends)."""
    env.reset(seed=0)
    t = time.perf_counter()
    for a in acts:
        *_, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset(seed=0)
    return 1000 * (time.perf_counter() - t) / len(acts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--house", default="BAT6_SETA_HOUSE44")
    ap.add_argument("--steps", type=int, default=200, help="steps timed per sensor and round")
    ap.add_argument("--rounds", type=int, default=3)
    ns = ap.parse_args()
    envs = {s: ScanEnv(house=ns.house, sensor=s) for s in SENSORS}
    acts = rng_for("perf-sensors").integers(0, 6, size=ns.steps)
    for env in envs.values():   # warm-up: the house built or read, numba compiled
        step_ms(env, acts[:5])
    times: dict[str, list[float]] = {s: [] for s in SENSORS}
    for _ in range(ns.rounds):
        for s, env in envs.items():
            times[s].append(step_ms(env, acts))
    ref = float(np.median(times["gray"]))
    print(f"CPU: {cpu_model()}; {ns.house}, {ns.steps} steps x {ns.rounds} rounds, one env")
    for s in SENSORS:
        got = float(np.median(times[s]))
        print(f"{s:11s} {got:6.2f} ms/step  ratio against gray {got / ref:5.2f}x")


if __name__ == "__main__":
    main()
