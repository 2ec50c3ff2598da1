"""Env resets: the coverage probe's build against the vectorised numpy rule it replaced (the
reference, measured in the same run), then a reset on a house the env has not seen and on one it
has.

    python perf/reset.py [--houses BAT3_SETB_HOUSE7,BAT8_SETC_HOUSE21,BAT10_SETD_HOUSE33]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from groundwork.machine import cpu_model
from scanrl.env import ScanEnv
from scanrl.recon.coverage import CoverageProbe
from scanrl.recon.tsdf import TSDFConfig
from scanrl.targets import house_target


def probe_by_numpy(gt_points: np.ndarray, cfg: TSDFConfig, threshold: float):
    """The reference: every candidate voxel of every point at once, then a distance mask."""
    n = cfg.dims
    r = int(np.ceil(threshold / cfg.voxel))
    off = np.stack(np.meshgrid(*[np.arange(-r, r + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    index, owner = [], []
    for s0 in range(0, len(gt_points), 1024):
        pts = np.asarray(gt_points[s0:s0 + 1024], dtype=np.float64)
        base = np.floor((pts - cfg.lo) / cfg.voxel).astype(np.int64)
        cand = base[:, None, :] + off[None, :, :]
        centres = cfg.lo + (cand + 0.5) * cfg.voxel
        close = np.linalg.norm(centres - pts[:, None, :], axis=2) <= threshold
        close &= ((cand >= 0) & (cand < n)).all(axis=2)
        index.append(((cand[..., 0] * n + cand[..., 1]) * n + cand[..., 2])[close])
        owner.append(np.nonzero(close)[0] + s0)
    return np.concatenate(index), np.concatenate(owner)


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--houses", default="BAT3_SETB_HOUSE7,BAT8_SETC_HOUSE21,BAT10_SETD_HOUSE33")
    args = ap.parse_args()
    ids = args.houses.split(",")
    cfg = TSDFConfig()
    warm = ScanEnv(house="BAT1_SETA_HOUSE1")
    warm.reset(seed=0)
    warm.step(0)   # compile or load every kernel first
    gt = house_target(ids[0]).gt_points
    ref = best_of(lambda: probe_by_numpy(gt, cfg, 2.8), 3)
    ours = best_of(lambda: CoverageProbe(gt, cfg, 2.8), 3)
    print(f"machine: {cpu_model()} ({os.cpu_count()} cores); {len(gt)} ground-truth points of {ids[0]}")
    print(f"coverage probe, numpy rule (reference): {1000 * ref:7.1f} ms")
    print(f"coverage probe, numba pass            : {1000 * ours:7.1f} ms   ({ref / ours:.1f}x the reference)")
    env = ScanEnv(houses=ids)
    first, again = [], []
    for h in ids:
        t = time.perf_counter()
        env.reset(seed=0, options={"house": h})
        first.append(time.perf_counter() - t)
    for h in ids:
        t = time.perf_counter()
        env.reset(seed=0, options={"house": h})
        again.append(time.perf_counter() - t)
    print("reset on a house not seen yet (build, target, tracking): " + ", ".join(f"{x:.2f} s" for x in first))
    print("reset on a house seen before (its target kept)        : " + ", ".join(f"{1000 * x:.1f} ms" for x in again))

    with tempfile.TemporaryDirectory() as store:
        ScanEnv(houses=ids, target_store=store)   # an env per house: each reset below misses memory
        for h in ids:
            ScanEnv(house=h, target_store=store).reset(seed=0)
        stored = []
        for h in ids:
            e = ScanEnv(house=h, target_store=store)
            t = time.perf_counter()
            e.reset(seed=0)
            stored.append(time.perf_counter() - t)
    print("reset on a stored house (a fresh env, the target read) : " + ", ".join(f"{1000 * x:.1f} ms" for x in stored)
          + f"   ({min(first) / max(stored):.0f}x-{max(first) / min(stored):.0f}x a build)")

    # a fresh process, numba's on-disk cache warm (the kernels above were compiled or loaded)
    code = ("import time; t0 = time.perf_counter(); from scanrl.env import ScanEnv; "
            "e = ScanEnv(house='BAT1_SETA_HOUSE1'); t1 = time.perf_counter(); e.reset(seed=0); e.step(0); "
            "print(t1 - t0, time.perf_counter() - t1)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    print(f"fresh process: imports {float(out[0]):.2f} s, then first reset and step {float(out[1]):.2f} s "
          "(house built in memory, kernels from numba's cache)")


if __name__ == "__main__":
    main()
