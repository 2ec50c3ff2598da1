"""What the service computes from the results table (the board's rows in rank order, each track's
part of the page), kept while the table is unchanged: rows are only ever inserted (triggers refuse
updates and deletes, :mod:`benchmark.leaderboard.db`), so its row count and largest id (of a
track's rows) name its state.

A cheap value (the JSON rows) is built by the reader that finds the table changed, so that it sees
its own new row; readers that arrive meanwhile are given the value before it rather than waiting.
A dear one (a track's figures: matplotlib, about a second of one core) is built in the background,
in another process so that it does not hold the server's GIL, and readers are given the value
before it until it is done: a busy board costs one build per new result, and no reader waits for
one but the very first.
"""
from __future__ import annotations

import sqlite3
import sys
import threading
from concurrent.futures import Executor
from typing import Any, Callable


def results_state(con: sqlite3.Connection, track: str | None = None) -> tuple[int, int]:
    """(rows, largest id) of the results table (of ``track``'s rows)."""
    where, args = (" WHERE track = ?", (track,)) if track else ("", ())
    n, top = con.execute(f"SELECT COUNT(*), COALESCE(MAX(id), 0) FROM results{where}", args).fetchone()
    return int(n), int(top)


class ResultsCache:
    """Values by key, each with the results table's state it was built from. ``background``: where
    the dear values are rebuilt (a process pool; made on first use by ``background()``)."""

    def __init__(self, background: Callable[[], Executor] | None = None):
        self._values: dict[Any, tuple[tuple[int, int], Any]] = {}
        self._locks: dict[Any, threading.Lock] = {}
        self._building: set[Any] = set()
        self._guard = threading.Lock()
        self._background = background

    def _lock(self, key: Any) -> threading.Lock:
        with self._guard:
            return self._locks.setdefault(key, threading.Lock())

    def get(self, con: sqlite3.Connection, key: Any, build: Callable[..., Any], args: tuple = (),
            track: str | None = None, dear: bool = False) -> Any:
        """The value under ``key``: ``build(*args)`` once the results table (``track``'s rows of
        it) has changed. ``dear``: rebuilt in the background, the value before given meanwhile."""
        state = results_state(con, track)
        hit = self._values.get(key)
        if hit is not None and hit[0] == state:
            return hit[1]
        if hit is not None and dear and self._background is not None:
            self._rebuild(key, build, args, state)
            return hit[1]
        lock = self._lock(key)
        if not lock.acquire(blocking=hit is None):
            return hit[1]   # being built by another reader: the value of a moment ago
        try:
            hit = self._values.get(key)
            if hit is not None and hit[0] == state:
                return hit[1]
            value = build(*args)
            self._values[key] = (state, value)
            return value
        finally:
            lock.release()

    def _rebuild(self, key: Any, build: Callable[..., Any], args: tuple, state: tuple[int, int]) -> None:
        with self._guard:
            if key in self._building:
                return
            self._building.add(key)

        def done(future) -> None:
            with self._guard:
                self._building.discard(key)
            exc = future.exception()
            if exc is not None:   # the value before stays; the next reader tries again
                print(f"leaderboard: rebuilding {key!r} failed: {type(exc).__name__}: {exc}", file=sys.stderr)
                return
            old = self._values.get(key)
            if old is None or old[0] <= state:
                self._values[key] = (state, future.result())

        self._background().submit(build, *args).add_done_callback(done)
