"""Per-token request rates: a sliding window of the last minute's requests, so that one client
cannot hold the service's threads (the daily submission limit is the database's, in
:func:`benchmark.leaderboard.jobs.submit_again_in`)."""
from __future__ import annotations

import math
import threading
import time
from collections import deque


class RequestRate:
    """At most ``per_minute`` requests a token in any 60 s; ``per_minute`` 0: no limit."""

    WINDOW_S = 60.0

    def __init__(self, per_minute: int, clock=time.monotonic):
        if per_minute < 0:
            raise ValueError(f"a rate limit is a number of requests a minute >= 0, got {per_minute}")
        self.per_minute, self._clock = per_minute, clock
        self._seen: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def wait_s(self, token_name: str) -> int:
        """0 and the request counted, or the whole seconds (>= 1) until the token may ask again."""
        if not self.per_minute:
            return 0
        now = self._clock()
        with self._lock:
            q = self._seen.setdefault(token_name, deque())
            while q and q[0] <= now - self.WINDOW_S:
                q.popleft()
            if len(q) >= self.per_minute:
                return max(1, math.ceil(q[0] + self.WINDOW_S - now))
            q.append(now)
            return 0
