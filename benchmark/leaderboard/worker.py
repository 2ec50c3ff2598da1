"""The leaderboard's evaluation process: ``python -m benchmark.leaderboard.worker --player P --track T
--out FILE``. It runs under the limits its parent set and writes its result file last,
atomically, so the parent sees a whole result or none."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from benchmark.evaluate import evaluate_player, summarise
from benchmark.metrics import padded_curve
from benchmark.tracks import track_episodes
from houses3k.core.atomic import write_text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="benchmark.leaderboard.worker")
    p.add_argument("--player", required=True)
    p.add_argument("--track", required=True)
    p.add_argument("--kind", default="discrete")
    p.add_argument("--max-houses", type=int, default=0)
    p.add_argument("--workers", type=int, default=0)
    p.add_argument("--out", required=True)
    ns = p.parse_args(argv)
    rows = []
    for group in track_episodes(ns.track, ns.kind, ns.max_houses):
        rows += evaluate_player(ns.player, list(group.houses), group.env, workers=ns.workers, progress=False)
    coverages = [[float(c) for c in r["coverage"].split()] for r in rows]
    horizon = max(len(c) for c in coverages) - 1
    curves = [padded_curve(c, horizon) for c in coverages]
    first = float(np.mean([c[0] for c in coverages]))
    curve = [first] + [float(x) for x in np.mean(curves, axis=0)]
    write_text(ns.out, json.dumps({"summary": summarise(rows), "curve": curve, "episodes": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
