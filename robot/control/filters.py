"""Discrete filters used by the controllers (vectorised over joints)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def lowpass_alpha(cutoff_hz: float, dt_s: float) -> float:
    """Smoothing factor of a first-order low-pass (backward Euler of 1 / (tau s + 1))."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (tau + dt_s)


class LowPass:
    """y += alpha (x - y); starts at the first input."""

    def __init__(self, cutoff_hz: float, dt_s: float, n: int) -> None:
        self.alpha = lowpass_alpha(cutoff_hz, dt_s)
        self.y = np.zeros(n)
        self._primed = False

    def __call__(self, x: F64) -> F64:
        if not self._primed:
            self.y = np.array(x, dtype=float)
            self._primed = True
        else:
            self.y += self.alpha * (np.asarray(x) - self.y)
        return self.y

    def reset(self) -> None:
        self._primed = False


class Differentiator:
    """Filtered derivative: (x_k - x_{k-1}) / dt through a first-order low-pass."""

    def __init__(self, cutoff_hz: float, dt_s: float, n: int) -> None:
        self.dt_s = dt_s
        self.lp = LowPass(cutoff_hz, dt_s, n)
        self.prev: F64 | None = None
        self.n = n

    def __call__(self, x: F64) -> F64:
        x = np.asarray(x, dtype=float)
        raw = np.zeros(self.n) if self.prev is None else (x - self.prev) / self.dt_s
        self.prev = x.copy()
        return self.lp(raw)

    def reset(self) -> None:
        self.prev = None
        self.lp.reset()


class PI:
    """u = Kp e + integral(Ki e dt), the integral clamped to +/- ``limit`` (anti-windup)."""

    def __init__(self, Kp: F64 | float, Ki: F64 | float, dt_s: float, n: int, limit: float) -> None:
        self.Kp = np.broadcast_to(np.asarray(Kp, dtype=float), (n,)).copy()
        self.Ki = np.broadcast_to(np.asarray(Ki, dtype=float), (n,)).copy()
        self.dt_s = dt_s
        self.limit = limit
        self.i = np.zeros(n)

    def __call__(self, e: F64) -> F64:
        self.i = np.clip(self.i + self.Ki * e * self.dt_s, -self.limit, self.limit)
        return self.Kp * e + self.i

    def reset(self) -> None:
        self.i[:] = 0.0
