"""The same generation job on the local executor (process pool, the reference) and on a local
Ray instance with the same number of CPUs; prints both wall times and their ratio, and checks
the two datasets hash the same.

    python perf/executor.py [--houses 1-6] [--batches 1-2] [--sets A-E] [--workers 0]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from groundwork.executor import default_workers
from houses3k.dataset import GenerateConfig, generate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batches", default="1-2")
    ap.add_argument("--sets", default="A-E")
    ap.add_argument("--houses", default="1-6")
    ap.add_argument("--workers", type=int, default=0)
    args = ap.parse_args()
    import ray

    workers = args.workers or default_workers()
    kw = dict(batches=args.batches, sets=args.sets, houses=args.houses, progress=False, workers=workers)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        local = generate(GenerateConfig(out=Path(tmp) / "local", **kw))
        t_local = time.perf_counter() - t
        t = time.perf_counter()
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        t_start = time.perf_counter() - t
        t = time.perf_counter()
        on_ray = generate(GenerateConfig(out=Path(tmp) / "ray", executor="ray", **kw))
        t_ray = time.perf_counter() - t
        ray.shutdown()
    same = local["dataset_hash"] == on_ray["dataset_hash"]
    n = local["houses"]
    print(f"{n} houses, {workers} CPUs: local processes {t_local:.1f} s ({n / t_local:.2f} houses/s), "
          f"Ray {t_ray:.1f} s ({n / t_ray:.2f} houses/s) plus {t_start:.1f} s to start Ray "
          f"-> Ray takes {t_ray / t_local:.2f}x the local time ({(t_ray + t_start) / t_local:.2f}x with start-up); "
          f"identical datasets: {same}")


if __name__ == "__main__":
    main()
