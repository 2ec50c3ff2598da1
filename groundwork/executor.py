"""Where long jobs run: local processes over all cores by default (no extra dependency), or
Ray tasks across a cluster (``executor="ray"``, the optional ``ray`` extra).

``run_tasks`` maps a picklable, importable function over task arguments and yields
``(task, result)`` as tasks finish, so callers show progress and keep what completed if they
are interrupted. Both executors retry a task whose worker process died (killed, out of memory)
up to ``retries`` times; an exception raised by the task itself is not retried, it is a bug or
bad input and is raised to the caller. The task functions write their outputs atomically to a
path every worker sees, or return them to the driver, so a retried task never leaves half a file.
"""
from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Iterable, Iterator

EXECUTORS = ("local", "ray")


class WorkerDied(RuntimeError):
    """A task's worker process died more often than the retries allow."""


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        return os.cpu_count() or 1


def run_tasks(fn: Callable[..., Any], tasks: Iterable[tuple], workers: int = 0, executor: str = "local",
              ray_address: str | None = None, retries: int = 3) -> Iterator[tuple[tuple, Any]]:
    """Yield (task, fn(*task)) as tasks finish.

    ``executor`` "local": a process pool of ``workers`` processes (0 = all cores; 1 = run in
    this process). "ray": one Ray task per item on the cluster at ``ray_address`` (default: the
    running or a new local instance, ``workers`` CPUs if given).
    """
    if executor == "ray":
        yield from _run_ray(fn, list(tasks), workers, ray_address, retries)
        return
    if executor != "local":
        raise ValueError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
    yield from _run_local(fn, list(tasks), workers, retries)


def _run_local(fn, tasks: list[tuple], workers: int, retries: int) -> Iterator[tuple[tuple, Any]]:
    """Processes are spawned (not forked): the parent may already hold thread pools
    (manifold3d's, BLAS), which forking would copy in a locked state."""
    workers = workers or default_workers()
    if workers == 1 or len(tasks) <= 1:
        for t in tasks:
            yield t, fn(*t)
        return
    ctx = mp.get_context("spawn")
    todo = list(tasks)
    deaths = 0
    while todo:
        with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
            pending = {pool.submit(fn, *t): t for t in todo}
            todo = []
            try:
                while pending:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        t = pending.pop(fut)
                        try:
                            res = fut.result()
                        except BrokenProcessPool:
                            todo.append(t)   # a worker died: this task runs again in a fresh pool
                            continue
                        yield t, res
            except BaseException:
                for fut in pending:
                    fut.cancel()
                pool.shutdown(wait=False, cancel_futures=True)
                raise
        if todo:
            deaths += 1
            if deaths > retries:
                raise WorkerDied(f"a worker process died {deaths} times; {len(todo)} task(s) unfinished")


def _run_ray(fn, tasks: list[tuple], workers: int, address: str | None, retries: int) -> Iterator[tuple[tuple, Any]]:
    try:
        # ray: an optional extra (pip install '.[ray]'), loaded only for --executor ray
        import ray
    except ImportError:
        raise ImportError("executor 'ray' needs Ray, an optional dependency: pip install 'houses3k[ray]' "
                          "(or pip install ray)") from None
    if not ray.is_initialized():
        kw: dict[str, Any] = {"ignore_reinit_error": True, "include_dashboard": False, "log_to_driver": False}
        if address:
            kw["address"] = address
        elif workers:
            kw["num_cpus"] = workers
        ray.init(**kw)
    # max_retries: Ray resubmits a task whose worker died; task exceptions are not retried
    remote = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=False)(fn)
    refs = {remote.remote(*t): t for t in tasks}
    try:
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                t = refs.pop(ref)
                try:
                    yield t, ray.get(ref)
                except ray.exceptions.WorkerCrashedError as exc:
                    raise WorkerDied(f"a Ray worker died more than {retries} times on a task: {exc}") from None
                except ray.exceptions.RayTaskError as exc:
                    raise exc.as_instanceof_cause() from None
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
