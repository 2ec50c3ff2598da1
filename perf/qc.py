"""Texture QC speed: where one house's time goes (render, SIFT extraction, matching, mapping, texture)
under the QC's defaults, as a ratio against the settings of the QC before dataset 1.5.0
(SIFT on the image doubled first, ``first_octave=-1``) measured on the same houses in the same
run, one process, houses one after the other.

    python perf/qc.py [--houses BAT1_SETA_HOUSE11,BAT9_SETA_HOUSE49] [--azimuths 36]
"""
from __future__ import annotations

import argparse
import platform
import subprocess
from dataclasses import replace

from houses3k.qc.campaign import _house_and_truth, check_house
from houses3k.qc.config import QCConfig

PHASES = ("render", "extract", "match", "map", "texture")
#: The QC settings the defaults are measured against: those before dataset 1.5.0.
REFERENCE = {"first_octave": -1, "min_coverage": 0.3, "min_registered": 0.9}


def _cpu() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        return next(line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        return platform.processor() or "unknown CPU"


def _line(name: str, phases: dict[str, float], total: float) -> str:
    parts = "  ".join(f"{p} {phases.get(p, 0.0):6.2f} s ({phases.get(p, 0.0) / total:4.0%})" for p in PHASES)
    return f"  {name:9s} {total:6.2f} s   {parts}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--houses", default="BAT1_SETA_HOUSE11,BAT9_SETA_HOUSE49", help="comma-separated house ids")
    ap.add_argument("--azimuths", type=int, default=None, help="views per ring (default: the QC's)")
    ns = ap.parse_args()
    ours = QCConfig() if ns.azimuths is None else QCConfig(azimuths=ns.azimuths)
    ref = replace(ours, **REFERENCE)
    print(f"texture QC, {ours.n_views} views of {ours.width}x{ours.height}; one process on {_cpu()}")
    totals = {"defaults": 0.0, "reference": 0.0}
    sums = {k: dict.fromkeys(PHASES, 0.0) for k in totals}
    for hid in ns.houses.split(","):
        house, gt = _house_and_truth(hid.strip(), 0)
        print(hid)
        for name, cfg in (("reference", ref), ("defaults", ours)):
            res, _ = check_house(house, gt, cfg)
            phases = res.phase_seconds
            total = sum(phases.get(p, 0.0) for p in PHASES)
            totals[name] += total
            for p in PHASES:
                sums[name][p] += phases.get(p, 0.0)
            print(_line(name, phases, total) + f"   registered {res.registered}/{res.views}, "
                  f"coverage {res.sfm_coverage:.1%}")
    print("all houses")
    for name in ("reference", "defaults"):
        print(_line(name, sums[name], totals[name]))
    print(f"ratio reference/defaults: {totals['reference'] / totals['defaults']:.2f}x faster; per phase: "
          + ", ".join(f"{p} {sums['reference'][p] / max(sums['defaults'][p], 1e-9):.2f}x" for p in PHASES))


if __name__ == "__main__":
    main()
