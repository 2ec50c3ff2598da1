"""``benchmark run``: Table 3 (one policy per batch and split) and the GenNBV protocol, and the
reports they write.
"""
from benchmark.runs.batches import run, run_batch, train_batch
from benchmark.runs.gennbv import run_gennbv
from benchmark.runs.report import table3

__all__ = ["run", "run_batch", "run_gennbv", "table3", "train_batch"]
