"""Setpoint limiting: joint motion toward a goal within speed and acceleration limits."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def limit_motion(q: F64, qd: F64, goal: F64, v_max: F64, a_max: F64, dt: float) -> tuple[F64, F64]:
    """One tick from (q, qd) toward ``goal``: speed within ``v_max``, acceleration within ``a_max``,
    slowing so it can stop at the goal. All joints are scaled together, so the path stays the
    straight line in joint space (near a pivot goal, on the path through the RCM)."""
    delta = goal - q
    v_des = delta / dt
    with np.errstate(divide="ignore", invalid="ignore"):
        v_stop = np.sqrt(2.0 * a_max * np.abs(delta))
        ratio = np.where(np.abs(v_des) > 0, np.minimum(v_max, v_stop) / np.abs(v_des), np.inf)
    v_des = v_des * min(1.0, float(np.min(ratio)))
    dv = v_des - qd
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_a = np.where(np.abs(dv) > 0, a_max * dt / np.abs(dv), np.inf)
    v = qd + dv * min(1.0, float(np.min(ratio_a)))
    q_new = q + v * dt
    # never pass the goal (the last step lands on it)
    passed = np.sign(goal - q_new) != np.sign(delta)
    q_new = np.where(passed & (delta != 0), goal, q_new)
    return q_new, np.where(passed, 0.0, v)
