"""Texture density against generation time: the generator's task (build a geometry, texture and
write its 5 sets, OBJ + USD) at several atlas densities, against the first one given (the
reference, measured in the same run); with the atlas size and the bytes written. ``--pictures
DIR`` also renders a 640x480 close view of one house at each density, to look at.

    python perf/texel_density.py [--densities 25,50,75] [--batches 1,6,10] [--houses 1-2] [--pictures DIR]
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

from groundwork.machine import cpu_model
from houses3k.builder import build_house
from houses3k.dataset import build_and_write
from houses3k.gallery import render_house, save_png
from houses3k.model.ids import parse_int_range


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--densities", default="25,50,75", help="texels per metre; the first is the reference")
    ap.add_argument("--batches", default="1,6,10")
    ap.add_argument("--houses", default="1-2")
    ap.add_argument("--pictures", type=Path, help="write a close view of BAT6_SETA_HOUSE44 at each density here")
    args = ap.parse_args()
    densities = [float(d) for d in args.densities.split(",")]
    batches = parse_int_range(args.batches, 1, 12, "batches")
    numbers = parse_int_range(args.houses, 1, 50, "houses")
    build_and_write(1, 1, ("A",), tempfile.mkdtemp(), 0, ("obj", "usd"), densities[0], {})   # warm imports
    n = len(batches) * len(numbers) * 5
    print(f"machine: {cpu_model()} ({os.cpu_count()} cores); {n} houses (batches {args.batches}, "
          f"geometries {args.houses}, sets A-E), one process")
    ref = None
    for tpm in densities:
        work = Path(tempfile.mkdtemp())
        t = time.perf_counter()
        for b in batches:
            for k in numbers:
                build_and_write(b, k, tuple("ABCDE"), str(work), 0, ("obj", "usd"), tpm, {})
        rate = n / (time.perf_counter() - t)
        size = sum(p.stat().st_size for p in work.rglob("*") if p.is_file())
        atlas = build_house("BAT6_SETA_HOUSE44", texels_per_m=tpm).texture.shape
        shutil.rmtree(work)
        ref = ref or rate
        print(f"{tpm:5.0f} texels/m ({100 / tpm:.1f} cm a texel): {rate:5.2f} houses/s, "
              f"{rate / ref:4.2f}x the reference; {size / n / 1e6:5.1f} MB a house; "
              f"BAT6_SETA_HOUSE44's atlas {atlas[1]}x{atlas[0]}")
        if args.pictures:
            args.pictures.mkdir(parents=True, exist_ok=True)
            house = build_house("BAT6_SETA_HOUSE44", texels_per_m=tpm)
            save_png(render_house(house, 640, 480, 30.0, 15.0),
                     args.pictures / f"BAT6_SETA_HOUSE44_{tpm:.0f}tpm.png")


if __name__ == "__main__":
    main()
