"""Discrete filters of one signal, on plain floats (the grasper's loops). The arm and the forceps
controllers run the same filters per joint in their compiled steps (:mod:`pneuma.robot.control.kernels`)."""

from __future__ import annotations

import math


def lowpass_alpha(cutoff_hz: float, dt_s: float) -> float:
    """Smoothing factor of a first-order low-pass (backward Euler of 1 / (tau s + 1))."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (tau + dt_s)


class LowPass:
    """y += alpha (x - y); starts at the first input."""

    def __init__(self, cutoff_hz: float, dt_s: float) -> None:
        self.alpha = lowpass_alpha(cutoff_hz, dt_s)
        self.y = 0.0
        self._primed = False

    def __call__(self, x: float) -> float:
        if not self._primed:
            self.y = float(x)
            self._primed = True
        else:
            self.y += self.alpha * (x - self.y)
        return self.y

    def reset(self) -> None:
        self._primed = False


class Differentiator:
    """Filtered derivative: (x_k - x_{k-1}) / dt through a first-order low-pass (0 at the first)."""

    def __init__(self, cutoff_hz: float, dt_s: float) -> None:
        self.dt_s = dt_s
        self.lp = LowPass(cutoff_hz, dt_s)
        self.prev: float | None = None

    def __call__(self, x: float) -> float:
        raw = 0.0 if self.prev is None else (x - self.prev) / self.dt_s
        self.prev = float(x)
        return self.lp(raw)

    def reset(self) -> None:
        self.prev = None
        self.lp.reset()


class PI:
    """u = Kp e + integral(Ki e dt), the integral clamped to +/- ``limit`` (anti-windup)."""

    def __init__(self, Kp: float, Ki: float, dt_s: float, limit: float) -> None:
        self.Kp = float(Kp)
        self.Ki = float(Ki)
        self.dt_s = dt_s
        self.limit = limit
        self.i = 0.0

    def __call__(self, e: float) -> float:
        self.i = min(max(self.i + self.Ki * e * self.dt_s, -self.limit), self.limit)
        return self.Kp * e + self.i

    def reset(self) -> None:
        self.i = 0.0
