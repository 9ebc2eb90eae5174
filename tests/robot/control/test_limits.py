"""limit_motion (pneuma.robot.control.limits) runs compiled: the same numbers, to the bit, as its
statement in numpy below, for still and moving goals, goals within one step and far away, and
joints at rest or moving."""

from __future__ import annotations

import numpy as np
from pneuma.robot.control.limits import limit_motion


def _numpy_limit_motion(q, qd, goal, v_max, a_max, dt, goal_qd=None):
    gv = np.zeros_like(q) if goal_qd is None else goal_qd
    delta = goal - q
    e = delta - gv * dt
    v_close = e / dt
    with np.errstate(divide="ignore", invalid="ignore"):
        v_stop = np.sqrt(2.0 * a_max * np.abs(e))
        ratio = np.where(np.abs(v_close) > 0, v_stop / np.abs(v_close), np.inf)
    v_des = gv + v_close * min(1.0, float(np.min(ratio)))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_v = np.where(np.abs(v_des) > 0, v_max / np.abs(v_des), np.inf)
    v_des = v_des * min(1.0, float(np.min(ratio_v)))
    dv = v_des - qd
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_a = np.where(np.abs(dv) > 0, a_max * dt / np.abs(dv), np.inf)
    v = qd + dv * min(1.0, float(np.min(ratio_a)))
    q_new = q + v * dt
    passed = (np.sign(goal - q_new) != np.sign(delta)) & (delta != 0)
    return np.where(passed, goal, q_new), np.where(passed, gv, v)


def test_compiled_limit_motion_is_the_numpy_statement_to_the_bit() -> None:
    rng = np.random.default_rng(0)
    for n in (4, 6):
        for _ in range(3000):
            q = rng.normal(0.0, 1.0, n)
            qd = rng.normal(0.0, 1.0, n) * (rng.random() < 0.7)
            goal = q + rng.normal(0.0, 0.01, n) * rng.choice([0.0, 1e-6, 1.0, 100.0], n)
            v_max, a_max = rng.uniform(0.1, 2.0, n), rng.uniform(0.5, 10.0, n)
            goal_qd = None if rng.random() < 0.5 else rng.normal(0.0, 0.5, n)
            got = limit_motion(q, qd, goal, v_max, a_max, 1e-3, goal_qd)
            want = _numpy_limit_motion(q, qd, goal, v_max, a_max, 1e-3, goal_qd)
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_a_far_goal_is_approached_within_the_limits_and_reached() -> None:
    q, qd = np.zeros(6), np.zeros(6)
    goal = np.array([0.5, -0.3, 0.2, 0.0, 0.1, -0.4])
    v_max, a_max = np.full(6, 0.5), np.full(6, 2.0)
    for _ in range(5000):
        q_new, qd_new = limit_motion(q, qd, goal, v_max, a_max, 1e-3)
        assert np.all(np.abs(qd_new) <= v_max + 1e-12)
        landed = q_new == goal  # the step that would pass the goal lands on it, at rest
        assert np.all((np.abs(qd_new - qd) <= a_max * 1e-3 + 1e-12) | landed)
        q, qd = q_new, qd_new
    np.testing.assert_allclose(q, goal, atol=1e-9)
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)
