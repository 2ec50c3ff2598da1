"""The leaderboard's evaluation process: ``python -m benchmark.leaderboard.worker --player P --track T
--out FILE [--validate]``. It runs under the limits its parent set: with ``--validate`` it first
checks the submitted file (:func:`benchmark.leaderboard.submission.validate`, whose test forward
pass runs the model), so nothing but this process ever runs a submitted model. It writes its
result file last, atomically, so the parent sees a whole result or none; a refused file is
exit code 3 with the reason in the file, a memory limit hit exit code 4."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from benchmark.ceilings import load_ceilings
from benchmark.evaluate import evaluate_player, summarise
from benchmark.leaderboard.scoring import progress_path
from benchmark.leaderboard.submission import EXIT_OUT_OF_MEMORY, EXIT_REFUSED, SubmissionError, validate
from benchmark.metrics import padded_curve
from benchmark.scores import METRICS_V2, summarise_v2, with_ceilings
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
    p.add_argument("--validate", action="store_true", help="check the submitted file before scoring it")
    ns = p.parse_args(argv)
    try:
        return _score(ns)
    except SubmissionError as exc:
        write_text(ns.out, json.dumps({"refused": exc.problem}))
        return EXIT_REFUSED
    except MemoryError:
        write_text(ns.out, json.dumps({"refused": "the model ran out of the memory limit"}))
        return EXIT_OUT_OF_MEMORY



def _score(ns) -> int:
    if ns.validate:
        ns.kind = validate(ns.player).kind
    ceilings = load_ceilings(ns.track)   # before any scoring: a track without them cannot be ranked
    rows = []
    groups = list(track_episodes(ns.track, ns.kind, ns.max_houses))
    total = sum(len(g.houses) for g in groups)
    progress = progress_path(ns.out)
    write_text(progress, json.dumps({"done": 0, "total": total}))
    for group in groups:
        rows += evaluate_player(ns.player, list(group.houses), group.env, workers=ns.workers, progress=False)
        write_text(progress, json.dumps({"done": len(rows), "total": total}))
    coverages = [[float(c) for c in r["coverage"].split()] for r in rows]
    horizon = max(len(c) for c in coverages) - 1
    curves = [padded_curve(c, horizon) for c in coverages]
    first = float(np.mean([c[0] for c in coverages]))
    curve = [first] + [float(x) for x in np.mean(curves, axis=0)]
    rows = with_ceilings(rows, ceilings)
    summary, stats = summarise(rows), summarise_v2(rows, ns.track)
    summary.update({m: stats["metrics"][m]["mean"]["value"] for m in METRICS_V2})
    write_text(ns.out, json.dumps({"summary": summary, "stats": stats, "curve": curve, "episodes": rows,
                                   "kind": ns.kind}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
