"""A rate limit on the robot's complaints: a flood of bad messages must not flood its event stream."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class _Bucket:
    tokens: float
    t: float
    suppressed: int = 0


class EventLimiter:
    """At most ``burst`` events of one kind at once, then ``rate_hz`` a second (a token bucket per
    kind). What is held back is counted, and said by the next event of that kind or by
    :meth:`overdue`."""

    def __init__(self, rate_hz: float = 10.0, burst: int = 20, clock: Callable[[], float] = time.monotonic):
        self.rate_hz = rate_hz
        self.burst = burst
        self.clock = clock
        self._buckets: dict[str, _Bucket] = {}
        self._lock = threading.Lock()

    def _refill(self, kind: str, now: float) -> _Bucket:
        b = self._buckets.get(kind)
        if b is None:
            b = self._buckets[kind] = _Bucket(float(self.burst), now)
        b.tokens = min(float(self.burst), b.tokens + (now - b.t) * self.rate_hz)
        b.t = now
        return b

    def admit(self, kind: str) -> tuple[bool, int]:
        """(publish this one?, how many of its kind were held back before it)."""
        with self._lock:
            b = self._refill(kind, self.clock())
            if b.tokens < 1.0:
                b.suppressed += 1
                return False, 0
            b.tokens -= 1.0
            held, b.suppressed = b.suppressed, 0
            return True, held

    def overdue(self) -> list[tuple[str, int]]:
        """(kind, count) of events held back that may be reported now (one token each)."""
        out = []
        with self._lock:
            now = self.clock()
            for kind in list(self._buckets):
                b = self._refill(kind, now)
                if b.suppressed and b.tokens >= 1.0:
                    b.tokens -= 1.0
                    out.append((kind, b.suppressed))
                    b.suppressed = 0
        return out
