"""Houses per second of dataset generation, against a reference measured in the same run.

Reference: every house built on its own (geometry, atlas and texel table rebuilt for each of
the 5 texture sets), as a naive generator would. Measured: the generator's task, which builds a
geometry once and textures and writes its 5 sets. Both write all formats and run the
trimesh reload check, in one process.

``--against DIR`` also times an earlier generator on the same houses, in a subprocess with
``DIR`` (a checkout of it, e.g. ``git worktree add /tmp/gen-1.2.0 dataset-1.2.0``) first on the
path, and prints this checkout's rate against it. The two take turns, ``--rounds`` times: a shared host's
speed drifts by more within minutes than the change being measured, and turns expose both to
the same drift. The first round compiles each checkout's kernels into its numba cache, so it is
shown and left out of the median ratio.

    python perf/generate.py [--houses 1-4] [--batches 1,6,10] [--against DIR] [--rounds 3]
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from houses3k.builder import build_house
from houses3k.dataset import build_and_write
from houses3k.export.house_files import write_house
from houses3k.model.ids import SETS, HouseId, parse_int_range
from houses3k.model.vocabulary import load_vocabulary
from houses3k.texture.paint import DEFAULT_TEXELS_PER_M

#: Run in the earlier generator's checkout: its own task on the same houses, its rate printed.
_EARLIER = """
import sys, tempfile, time
from houses3k.dataset import build_and_write
from houses3k.texture.paint import DEFAULT_TEXELS_PER_M
batches, numbers = eval(sys.argv[1]), eval(sys.argv[2])
build_and_write(1, 1, ("A",), tempfile.mkdtemp(), 0, ("obj", "usd"), DEFAULT_TEXELS_PER_M, {})
out = tempfile.mkdtemp()
t = time.perf_counter()
for b in batches:
    for k in numbers:
        build_and_write(b, k, tuple("ABCDE"), out, 0, ("obj", "usd"), DEFAULT_TEXELS_PER_M, {})
print(len(batches) * len(numbers) * 5 / (time.perf_counter() - t))
"""


def earlier_rate(checkout: Path, batches: list[int], numbers: list[int]) -> float:
    """Houses/s of the generator in ``checkout`` on the same houses (its own default density)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    done = subprocess.run([sys.executable, "-c", _EARLIER, repr(batches), repr(numbers)], env=env,
                          capture_output=True, text=True, check=True, cwd=checkout)
    return float(done.stdout.strip().splitlines()[-1])


def checkout_rate(batches: list[int], numbers: list[int]) -> float:
    """Houses/s of this checkout's generator task on the given geometries, all 5 sets each."""
    out = tempfile.mkdtemp()
    t = time.perf_counter()
    for b in batches:
        for k in numbers:
            build_and_write(b, k, tuple(SETS), out, 0, ("obj", "usd"), DEFAULT_TEXELS_PER_M, {})
    rate = len(batches) * len(numbers) * len(SETS) / (time.perf_counter() - t)
    shutil.rmtree(out)
    return rate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batches", default="1,6,10")
    ap.add_argument("--houses", default="1-2")
    ap.add_argument("--against", type=Path, default=None, help="checkout of an earlier generator to time too")
    ap.add_argument("--rounds", type=int, default=3, help="turns of this checkout and the earlier one (--against)")
    args = ap.parse_args()
    if args.rounds < 2:
        ap.error("--rounds: at least 2 (the first is a warm-up)")
    batches = parse_int_range(args.batches, 1, 12, "batches")
    numbers = parse_int_range(args.houses, 1, 50, "houses")
    vocab = load_vocabulary()
    build_and_write(1, 1, ("A",), tempfile.mkdtemp(), 0, ("obj", "usd"), DEFAULT_TEXELS_PER_M, {})   # warm up
    work = Path(tempfile.mkdtemp())
    n = len(batches) * len(numbers) * len(SETS)

    t = time.perf_counter()
    for b in batches:
        for k in numbers:
            for s in SETS:
                write_house(build_house(HouseId(b, s, k), vocab=vocab), work / "ref", ("obj", "usd"))
    ref = n / (time.perf_counter() - t)
    shutil.rmtree(work)
    gen = checkout_rate(batches, numbers)
    print(f"houses: {n} (batches {args.batches}, geometries {args.houses}, sets A-E), one process")
    print(f"reference, each house built alone : {ref:6.2f} houses/s")
    print(f"generator, geometry shared by sets: {gen:6.2f} houses/s")
    print(f"ratio generator / reference       : {gen / ref:6.2f}x")
    if args.against is None:
        return
    ratios = []
    for r in range(args.rounds):
        old = earlier_rate(args.against, batches, numbers)
        current = checkout_rate(batches, numbers)
        note = "  (warm-up: left out)" if r == 0 else ""
        print(f"round {r + 1}: this checkout {current:6.2f}, earlier ({args.against}) {old:6.2f} houses/s: "
              f"{current / old:.2f}x{note}")
        if r:
            ratios.append(current / old)
    print(f"this checkout / earlier, median of rounds 2-{args.rounds}: {statistics.median(ratios):.2f}x")


if __name__ == "__main__":
    main()
