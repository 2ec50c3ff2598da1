"""The exact ceiling's search against the beam search it takes as its incumbent (the reference,
measured in the same run), on geometry test houses in their batch's env; and the path-free bound's
branch and bound against scipy's milp on HiGHS, on the same houses' masks.

    python perf/ceiling.py [--houses BAT1_SETA_HOUSE18,BAT10_SETA_HOUSE12]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from benchmark.tracks import track_episodes
from groundwork.machine import cpu_model
from scanrl.bounds import exact_fewest, fewest_steps
from scanrl.bounds.cover import fewest_views, fewest_views_milp
from scanrl.bounds.exact import count_needed
from scanrl.bounds.views import PoseGraph, view_masks
from scanrl.env import ScanEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--houses", default="BAT1_SETA_HOUSE18,BAT10_SETA_HOUSE12")
    ap.add_argument("--beam", type=int, default=300)
    ns = ap.parse_args()
    envs = {h: g.env for g in track_episodes("geometry", "discrete", 0) for h in g.houses}
    print(f"CPU: {cpu_model()}")
    warm = ScanEnv(house=ns.houses.split(",")[0], config=envs[ns.houses.split(",")[0]])
    exact_fewest(warm, max_steps=3, beam=2)               # numba's compiles, out of the timings
    fewest_views(np.eye(4, dtype=bool), 1, 0)
    for h in ns.houses.split(","):
        if h not in envs:
            raise SystemExit(f"{h}: not a geometry test house")
        env = ScanEnv(house=h, config=envs[h])
        env.reset(seed=0)
        t = time.perf_counter()
        beam = fewest_steps(env, beam=ns.beam)
        t_beam = time.perf_counter() - t
        t = time.perf_counter()
        exact = exact_fewest(env, beam=ns.beam)
        t_exact = time.perf_counter() - t
        print(f"{h}: beam {ns.beam} {beam.steps} steps in {t_beam:.2f} s; exact {exact.lower}-{exact.upper} "
              f"({'proven' if exact.proven else 'bounded'}, {exact.nodes:,} nodes) in {t_exact:.2f} s "
              f"(the beam included) -> ratio {t_exact / t_beam:.2f}x")
        graph = PoseGraph(env.cfg)
        seen = view_masks(env)
        masks = np.stack([seen(p) for p in graph.poses])
        need = count_needed(env.terminal_coverage, masks.shape[1])
        t = time.perf_counter()
        bb = fewest_views(masks, need, graph.start)
        t_bb = time.perf_counter() - t
        t = time.perf_counter()
        ref = fewest_views_milp(masks, need, graph.start)
        t_milp = time.perf_counter() - t
        print(f"  path-free bound: {bb[0]} views by branch and bound in {t_bb * 1e3:.1f} ms, {ref[0]} by milp in "
              f"{t_milp:.2f} s -> ratio {t_bb / t_milp:.4f}x")


if __name__ == "__main__":
    main()
