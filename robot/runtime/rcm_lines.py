"""The shaft lines a hand-guided tool sweeps, kept for the automatic RCM detection
(:func:`pneuma.robot.model.rcm_fit.fit_fulcrum`; seed 002 section 5 names it as the next step).

Sampled from the measured joints by the same forward kinematics the robot runs (seed 002 eq. (1)-(2)),
decimated to ``RcmDetectParams.sample_rate_hz`` and bounded to its ``buffer_s``: a ring of arrays,
no allocation per sample.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model import arm as am
from pneuma.robot.model.params import ArmParams
from pneuma.robot.model.params.rcm import RcmDetectParams
from pneuma.robot.model.rcm_fit import RcmFit, fit_fulcrum

F64 = NDArray[np.float64]


class ShaftLines:
    """A bounded, decimated record of shaft lines: tip (m, base), shaft axis (base) and time (s)."""

    def __init__(self, params: RcmDetectParams, arm: ArmParams) -> None:
        self.p = params
        self.arm = arm
        self.capacity = max(1, round(params.buffer_s * params.sample_rate_hz))
        self.period_s = 1.0 / params.sample_rate_hz
        self._tip = np.zeros((self.capacity, 3))
        self._axis = np.zeros((self.capacity, 3))
        self._t = np.zeros(self.capacity)
        self._n = 0
        self._head = 0
        self._next_s = -np.inf

    def __len__(self) -> int:
        return self._n

    def clear(self) -> None:
        self._n = 0
        self._head = 0
        self._next_s = -np.inf

    def offer(self, now_s: float, q_rad: F64) -> None:
        """Record the shaft line of the joints ``q_rad`` if a sample period has passed."""
        if now_s < self._next_s:
            return
        self._next_s = now_s + self.period_s - 1e-9
        pose = am.forward(q_rad, self.arm)
        i = self._head
        self._tip[i] = pose.p_base_tip
        self._axis[i] = am.shaft_axis(pose.R_base_tip)
        self._t[i] = now_s
        self._head = (i + 1) % self.capacity
        self._n = min(self._n + 1, self.capacity)

    def arrays(self) -> tuple[F64, F64, F64]:
        """Tips, axes and times, oldest first."""
        idx = (np.arange(self._n) + self._head - self._n) % self.capacity
        return self._tip[idx], self._axis[idx], self._t[idx]

    def fit(self) -> RcmFit:
        tips, axes, _ = self.arrays()
        return fit_fulcrum(tips, axes, self.arm.geometry.Lt_m, self.p)
