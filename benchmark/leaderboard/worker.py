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

from benchmark.leaderboard.scoring import progress_path
from benchmark.leaderboard.submission import EXIT_OUT_OF_MEMORY, EXIT_REFUSED, SubmissionError, validate
from benchmark.scoring.against_ceilings import score_track
from groundwork.atomic import write_text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="benchmark.leaderboard.worker")
    p.add_argument("--player", required=True)
    p.add_argument("--track", required=True)
    p.add_argument("--kind", default="discrete")
    p.add_argument("--max-houses", type=int, default=0)
    p.add_argument("--workers", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--sensor", default=None, help="the sensor the policy sees through (default: its card's, else gray)")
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
    progress = progress_path(ns.out)

    def report(done: int, total: int) -> None:
        write_text(progress, json.dumps({"done": done, "total": total}))

    doc = score_track(ns.player, ns.track, ns.kind, ns.max_houses, workers=ns.workers, on_group=report,
                      sensor=ns.sensor)
    write_text(ns.out, json.dumps({**doc, "kind": ns.kind}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
