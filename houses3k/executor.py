"""Where long jobs run: local processes over all cores by default (no extra dependency).

``run_tasks`` maps a picklable function over task arguments and yields results as they finish,
so callers can show progress and keep what completed if they are interrupted.
"""
from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterable, Iterator


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        return os.cpu_count() or 1


def run_tasks(fn: Callable[..., Any], tasks: Iterable[tuple], workers: int = 0) -> Iterator[tuple[tuple, Any]]:
    """Yield (task, fn(*task)) as tasks finish. ``workers`` 0 = all cores, 1 = this process.

    Processes are spawned (not forked): the parent may already hold thread pools (manifold3d's,
    BLAS), which forking would copy in a locked state.
    """
    tasks = list(tasks)
    workers = workers or default_workers()
    if workers == 1 or len(tasks) <= 1:
        for t in tasks:
            yield t, fn(*t)
        return
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx) as pool:
        pending = {pool.submit(fn, *t): t for t in tasks}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    t = pending.pop(fut)
                    yield t, fut.result()
        except BaseException:
            for fut in pending:
                fut.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
