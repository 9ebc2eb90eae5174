"""Latencies over a sliding window: the median, the 99th percentile and the worst of the last 10 s.

The robot keeps one for the pivot setpoints it takes (made -> taken), the console one per scene for
the age of what it draws (docs/console.md, "Latency"). Pure: the caller gives the times.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)

WINDOW_S = 10.0
"""The issue's window (issue 16, item 3): p50 and p99 over the last 10 s."""
MAX_SAMPLES = 4096
"""Bound on what is kept: 10 s of a 100 Hz stream is 1000; a scene at 30 Hz, 300."""
WARN_S = 0.100
"""Past this, a latency is shown as a warning: the acceptable delay of pneumatic surgical
teleoperation (issue 16's anchor, 100 ms or less)."""


class LatencyWindow:
    """(time it was measured, latency) samples of the last :data:`WINDOW_S`; thread-safe."""

    def __init__(self, window_s: float = WINDOW_S, max_samples: int = MAX_SAMPLES) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque(maxlen=max_samples)
        self._lock = threading.Lock()

    def add(self, at_s: float, latency_s: float) -> None:
        """One sample measured at ``at_s`` (the caller's monotonic clock, s)."""
        with self._lock:
            self._samples.append((at_s, latency_s))

    def stats(self, now_s: float) -> P.LatencyStats | None:
        """The window ending at ``now_s`` (the clock of :meth:`add`); None when it holds no sample."""
        with self._lock:
            while self._samples and self._samples[0][0] < now_s - self.window_s:
                self._samples.popleft()
            values = np.array([v for _, v in self._samples])
        if values.size == 0:
            return None
        p50, p99 = np.percentile(values, [50.0, 99.0])
        return P.LatencyStats(
            p50_s=float(p50),
            p99_s=float(p99),
            max_s=float(values.max()),
            count=int(values.size),
            window_s=self.window_s,
        )
