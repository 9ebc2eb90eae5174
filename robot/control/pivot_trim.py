"""The pivot servo's joint trim: the standing tracking error integrated out of the joint references.

Seed 002's joint cascades (Table 1) are PD loops with the gravity feedforward of eq. (18)-(19).
Where the gravity model is off (the masses and the balancing spring are known to some per cent),
each joint settles off its reference by the model's error over K_pp; in pivot mode those offsets,
a few tenths of a degree, move the shaft millimetres off the RCM. The trim adds to each reference
the integral of its joint's error, ``trim <- trim + k_i dt (q_ref - q)``, kept within
``pivot_trim_max_rad``: slow beside the 2 Hz loop, so it removes the offset and leaves the dynamics
to the cascades (rates and bound in :class:`pneuma.robot.model.params.gains.ArmGains`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params import NOMINAL, RobotParams

F64 = NDArray[np.float64]
LEARN_EVERY_TICKS = 5
"""The trim integrates every 5th tick (200 Hz, 5 ticks' worth): its 0.5 s time constant needs no
more, and the loop spends 8 us a tick on it otherwise."""


class PivotTrim:
    """The six joints' trims (rad); zero until :meth:`update` is called, back to zero on :meth:`reset`."""

    def __init__(self, params: RobotParams = NOMINAL, dt_s: float = 1e-3) -> None:
        g = params.gains.arm
        self._k_dt = np.asarray(g.pivot_trim_rate_per_s, dtype=float) * float(dt_s) * LEARN_EVERY_TICKS
        self._tick = 0
        self._max_rad = float(g.pivot_trim_max_rad)
        self.trim_rad = np.zeros(6)
        self._active = False

    @property
    def active(self) -> bool:
        """Updated since the last :meth:`take`."""
        return self._active

    def take(self) -> F64:
        """The trim (rad), handed over as pivot mode ends, and back to zero: the arm's setpoint
        takes it on (:meth:`ArmCascade.carry`), so that the reference does not jump."""
        out = self.trim_rad
        self.trim_rad = np.zeros(6)
        self._active = False
        return out

    def update(self, q_ref_rad: F64, q_rad: F64, learning: bool = True) -> F64:
        """This tick's trimmed reference: ``q_ref_rad`` plus the trim, after integrating the error
        of the measured joints ``q_rad`` against it (a new array). ``learning`` False keeps the trim
        as it is: the robot learns it only while the pivot setpoint moves, so that an arm held still
        on a sensor that froze (its reading no longer the joint's) is not pushed off by it."""
        self._active = True
        self._tick = (self._tick + 1) % LEARN_EVERY_TICKS
        if learning and not self._tick:
            step = self.trim_rad + self._k_dt * (q_ref_rad - q_rad)
            self.trim_rad = np.minimum(np.maximum(step, -self._max_rad), self._max_rad)
        return q_ref_rad + self.trim_rad
