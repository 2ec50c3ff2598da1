"""Start-up of the three commands: ``PROG --help`` in a fresh interpreter, as a ratio against
two references measured in the same run: the bare interpreter (``python -c pass``, the floor) and
the same help with every subcommand's parser built (what each ``--help`` cost when building the
parser imported every subcommand's needs).

    python perf/cli_help.py [--repeat 5]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

from groundwork.machine import cpu_model

PROGS = ("houses3k", "scanrl", "benchmark")


def seconds(code: str, repeat: int) -> float:
    """Median wall seconds of ``python -c CODE``, its output dropped."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each, the median kept")
    args = ap.parse_args()
    bare = seconds("pass", args.repeat)
    print(f"{cpu_model()}; bare interpreter {bare:.3f} s")
    for prog in PROGS:
        lazy = seconds(f"import {prog}.cli as c\ntry:\n    c.main(['--help'])\nexcept SystemExit:\n    pass",
                       args.repeat)
        full = seconds(f"import {prog}.cli as c\ntry:\n    c.build_parser().parse_args(['--help'])\n"
                       "except SystemExit:\n    pass", args.repeat)
        print(f"{prog} --help: {lazy:.3f} s = {lazy / bare:.1f}x the bare interpreter, {lazy / full:.2f}x "
              f"the every-subcommand parser ({full:.3f} s)")


if __name__ == "__main__":
    main()
