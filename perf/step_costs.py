"""Where an env step's time goes: a cost table per step, one env and the vector envs.

    python perf/step_costs.py [--house ID] [--steps 400] [--envs 4] [--processes 0]

Rows (milliseconds per env step, and their share of the step):

- move: the action to the next pose (``ScanEnv.move``);
- rays: the camera rays of the view (``Scene.rays``: the ground and the shading read them);
- rasterise: the house's z-buffer and the ground's hits (``Scene._raster_hits``);
- shade: colour to luma, depth and the house mask (``Scene._shade``);
- observation: the luma resized to the observation, the depth masked to the house
  (``ScanEnv.frame_from``);
- fusion: the TSDF update (``TSDF.integrate`` less its coverage);
- coverage: the tracked coverage's recount, which runs inside the fusion kernel: timed by fusing
  the episode's recorded frames again into a grid that tracks the target and one that does not;
- Python: the rest of ``ScanEnv.step`` (stacking the observation, the reward, the info dict).

For a vector env the parts are summed over its threads (CPU time per env step), beside the wall
time per env step; a sharded env adds what the caller's process spends waiting for its workers
and what a shard's reply costs to pickle and unpickle (the pipe's IPC, both ends).

The figure to move is the single env's step against its floor, the sum of its kernels
(rasterise, shade, fusion, coverage), measured in the same run.
"""
from __future__ import annotations

import argparse
import pickle
import threading
import time
from contextlib import ExitStack, contextmanager

import numpy as np

from groundwork.machine import cpu_model
from houses3k.render.scene import Scene
from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.recon.tsdf import TSDF
from scanrl.vector.inprocess import ScanVecEnv
from scanrl.vector.sharded import ShardedScanVecEnv

HOUSE = "BAT6_SETA_HOUSE44"
PARTS = (("move", ScanEnv, "move"), ("rays", Scene, "rays"), ("rasterise", Scene, "_raster_hits"),
         ("shade", Scene, "_shade"), ("observation", ScanEnv, "frame_from"), ("fusion", TSDF, "integrate"))
KERNELS = ("rasterise", "shade", "fusion", "coverage")


class Clock:
    """Seconds spent in named methods, summed over calls and threads."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._lock = threading.Lock()

    @contextmanager
    def timing(self, name: str, owner: type, attr: str):
        """Time every call of ``owner.attr`` (a class's method) while the block runs."""
        orig = getattr(owner, attr)

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return orig(*args, **kwargs)
            finally:
                dt = time.perf_counter() - t
                with self._lock:
                    self.seconds[name] = self.seconds.get(name, 0.0) + dt

        setattr(owner, attr, timed)
        try:
            yield
        finally:
            setattr(owner, attr, orig)

    @contextmanager
    def parts(self):
        with ExitStack() as stack:
            for name, owner, attr in PARTS:
                stack.enter_context(self.timing(name, owner, attr))
            yield


def actions(n: int, seed: int) -> np.ndarray:
    return np.random.Generator(np.random.PCG64(seed)).integers(0, 6, size=n)


def record_frames(env: ScanEnv, steps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The (depth, camera-to-world) frames an episode of ``steps`` random steps fuses."""
    frames = []
    orig = TSDF.integrate

    def keep(grid, depth, pose, *intr):
        frames.append((depth.copy(), pose.copy()))
        return orig(grid, depth, pose, *intr)

    TSDF.integrate = keep
    try:
        env.reset(seed=0)
        for a in actions(steps, 3):
            env.step(int(a))
    finally:
        TSDF.integrate = orig
    return frames


def coverage_cost(env: ScanEnv, frames, repeats: int = 3) -> float:
    """Seconds per frame that tracking the target's coverage adds to fusing ``frames``."""
    c = env.depth_camera
    intr = (c.fx, c.fy, c.cx, c.cy)

    def fuse_all(track: bool) -> float:
        best = np.inf
        for _ in range(repeats):
            grid = TSDF(env.cfg.tsdf)
            if track:
                grid.track(env.target.probe)
            t = time.perf_counter()
            for depth, pose in frames:
                grid.integrate(depth, pose, *intr)
            best = min(best, time.perf_counter() - t)
        return best

    return max(0.0, (fuse_all(True) - fuse_all(False)) / len(frames))


def single_table(house: str, steps: int, cfg: EnvConfig) -> tuple[dict[str, float], float]:
    """(ms per step by part, ms per step in all) of one env stepping ``steps`` random actions."""
    env = ScanEnv(house=house, config=cfg)
    env.reset(seed=0)
    for a in actions(20, 1):          # warm-up: numba's cache, the grid's first pages
        env.step(int(a))
    env.reset(seed=0)
    clock = Clock()
    with clock.parts():
        t = time.perf_counter()
        for a in actions(steps, 0):
            env.step(int(a))
        total = time.perf_counter() - t
    cov = coverage_cost(env, record_frames(env, min(steps, 150)))
    ms = {k: 1e3 * v / steps for k, v in clock.seconds.items()}
    ms["coverage"] = 1e3 * cov
    ms["fusion"] -= ms["coverage"]
    ms["Python"] = 1e3 * total / steps - sum(ms.values())
    return ms, 1e3 * total / steps


def vector_table(venv, n_envs: int, steps: int, sharded: bool) -> tuple[dict[str, float], float]:
    """(ms per env step by part, summed over threads; wall ms per env step) of ``venv``."""
    venv.reset(seed=0)
    for k in range(20):
        venv.step(actions(n_envs, 2 + k))
    clock = Clock()
    rounds = max(1, steps // n_envs)
    with ExitStack() as stack:
        stack.enter_context(clock.parts())
        if sharded:   # the caller's wait for its workers, after its own shard's step
            stack.enter_context(clock.timing("waiting for workers", type(venv._conns[0]), "recv"))
        t = time.perf_counter()
        for k in range(rounds):
            venv.step(actions(n_envs, 100 + k))
        wall = time.perf_counter() - t
    ms = {k: 1e3 * v / (rounds * n_envs) for k, v in clock.seconds.items()}
    if sharded:
        reply = ("ok", venv._local.step_envs(actions(venv._sizes[-1], 7)), None)
        t = time.perf_counter()
        for _ in range(200):
            pickle.loads(pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
        ms["IPC (pickle, both ends)"] = 1e3 * (time.perf_counter() - t) / 200 / venv._sizes[-1]
    venv.close()
    return ms, 1e3 * wall / (rounds * n_envs)


def print_table(title: str, ms: dict[str, float], step_ms: float) -> None:
    print(f"\n{title}: {step_ms:.3f} ms per env step ({1e3 / step_ms:.0f} steps/s)")
    for name, v in ms.items():
        print(f"  {name:<26} {v:7.3f} ms  {100 * v / step_ms:5.1f}%")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--house", default=HOUSE, help="house id (default: the paper's single-house one)")
    ap.add_argument("--steps", type=int, default=400, help="env steps timed per table")
    ap.add_argument("--envs", type=int, default=4, help="envs of the vector envs")
    ap.add_argument("--processes", type=int, default=0,
                    help="processes of the sharded vector env, this one included (0: one per core)")
    args = ap.parse_args()
    cfg = EnvConfig(max_steps=10_000, terminal_coverage=1.0, keep_frames=False)
    print(f"CPU: {cpu_model()}; house {args.house}; depth {cfg.depth_width}x{cfg.depth_height}, "
          f"obs {cfg.frame_stack}x{cfg.image_size}x{cfg.image_size}, TSDF {cfg.tsdf.dims}^3")

    ms, step_ms = single_table(args.house, args.steps, cfg)
    print_table("one env", ms, step_ms)
    floor = sum(ms[k] for k in KERNELS)
    print(f"  its kernels alone ({', '.join(KERNELS)}): {floor:.3f} ms; the step at "
          f"{floor / step_ms:.2f}x its floor's speed")

    vec, vec_ms = vector_table(ScanVecEnv(args.envs, house=args.house, config=cfg), args.envs, args.steps, False)
    print_table(f"vector env, {args.envs} envs in one process (parts summed over its threads)", vec, vec_ms)
    sharded = ShardedScanVecEnv(args.envs, processes=args.processes or None, house=args.house, config=cfg)
    shards = len(sharded._procs) + 1
    sh, sh_ms = vector_table(sharded, args.envs, args.steps, True)
    print_table(f"vector env, {args.envs} envs over {shards} processes (this process's parts)", sh, sh_ms)
    print(f"\nvector env over one env: in one process {step_ms / vec_ms:.2f}x, over {shards} processes "
          f"{step_ms / sh_ms:.2f}x")


if __name__ == "__main__":
    main()
