"""Pivot motion about the registered RCM (seed 002 section 2.3 and 4.3).

Each control tick a pivot setpoint (yaw, pitch, depth, roll) becomes the tool pose of eq. (14)-(17),
the inverse kinematics of eq. (3)-(10) gives the joint setpoints, and those are rate-limited to the
joints' velocity limits before they reach the joint controllers. An unreachable or out-of-limits
pose is refused with its reason, and the last good setpoint is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL, RobotParams

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class PivotRefusal:
    pivot: pv.PivotPose
    reason: str


class PivotServo:
    def __init__(
        self, p_base_rcm: F64, q_start: F64, params: RobotParams = NOMINAL, dt_s: float = 1e-3
    ) -> None:
        self.p = params
        self.rcm = np.asarray(p_base_rcm, dtype=float)
        self.q_cmd = np.asarray(q_start, dtype=float).copy()
        self.q_goal = self.q_cmd.copy()
        self.max_step = np.asarray(params.arm.limits.qd_max_rad_s) * dt_s
        self.last_refusal: PivotRefusal | None = None

    def set_pivot(self, pivot: pv.PivotPose) -> PivotRefusal | None:
        """Solve for ``pivot``; on success it becomes the goal, otherwise the refusal says why."""
        sol = pv.solve(self.rcm, pivot, self.p, q_seed=self.q_goal)
        if not sol.reachable:
            self.last_refusal = PivotRefusal(pivot, sol.reason)
            return self.last_refusal
        self.q_goal = sol.ik.joints_rad
        return None

    def step(self) -> F64:
        """The joint setpoints for this tick: toward the goal within the velocity limits, all
        joints scaled together."""
        delta = self.q_goal - self.q_cmd
        # one factor for all joints, so that a limited step stays on the path through the RCM
        worst = float(np.max(np.abs(delta) / self.max_step))  # ticks the slowest joint needs
        self.q_cmd = self.q_cmd + (delta if worst <= 1.0 else delta / worst)
        return self.q_cmd.copy()
