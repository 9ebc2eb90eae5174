"""The paced loop: ticks at a fixed rate on the wall clock. A late tick is caught up (ticks run back
to back, so simulated IO stays in lockstep and control never depends on scheduler jitter) and
counted; a loop too far behind skips ahead and counts what it skipped."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

MAX_CATCH_UP_TICKS = 50
"""Behind by more than this many periods, the loop skips ahead instead of racing to catch up."""


@dataclass(frozen=True)
class TimingStats:
    rate_hz: float
    period_s: float
    p99_lateness_s: float
    max_lateness_s: float
    missed_deadlines: int
    ticks: int


class Pacer:
    def __init__(self, rate_hz: float, clock: Callable[[], float] = time.monotonic) -> None:
        if not 1.0 <= rate_hz <= 10_000.0:
            raise ValueError(f"rate {rate_hz} Hz outside [1, 10000] Hz")
        self.rate_hz = rate_hz
        self.period = 1.0 / rate_hz
        self.clock = clock
        self.ticks = 0
        self.missed = 0
        self._lateness: deque[float] = deque(maxlen=2000)
        self._starts: deque[float] = deque(maxlen=2000)
        self._lock = threading.Lock()

    def run(self, tick: Callable[[float], None], stop: threading.Event) -> None:
        """Call ``tick(t)`` with the loop's own time t = ticks x period until ``stop`` is set."""
        start = self.clock()
        next_due = start
        while not stop.is_set():
            now = self.clock()
            if now < next_due:
                time.sleep(min(next_due - now, 0.002))
                continue
            late = now - next_due
            if late > MAX_CATCH_UP_TICKS * self.period:
                skipped = int(late / self.period)
                with self._lock:
                    self.missed += skipped
                next_due += skipped * self.period
                late -= skipped * self.period
            tick(self.ticks * self.period)
            with self._lock:
                self.ticks += 1
                self._lateness.append(late)
                self._starts.append(now)
                if late > self.period:
                    self.missed += 1
            next_due += self.period
            if self.clock() >= next_due:
                time.sleep(0)  # behind: still let the network threads in between ticks

    def stats(self) -> TimingStats:
        with self._lock:
            lat = np.array(self._lateness) if self._lateness else np.zeros(1)
            starts = np.array(self._starts)
            period = float(np.mean(np.diff(starts))) if starts.size > 1 else self.period
            return TimingStats(
                self.rate_hz, period, float(np.percentile(lat, 99)), float(lat.max()), self.missed, self.ticks
            )
