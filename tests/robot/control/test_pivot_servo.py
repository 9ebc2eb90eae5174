"""The pivot servo (seed 002 section 2.3, 4.3), the one the robot runs: pivot setpoints are limited
into the pivot box, cone and depth window, followed at the pivot rate limits, solved by the inverse
kinematics and handed to the arm cascade's joint limiting; an unsolvable one is refused and the servo
stops at the last good solution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from pneuma.robot.control.arm_cascade import ArmCascade
from pneuma.robot.control.pivot import IK_EVERY_TICKS, PivotServo
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL

RCM = pv.default_rcm()
Q_NOMINAL = np.array(NOMINAL.pivot.nominal_joints_rad)
DT = 1e-3
MAX_STEP = np.asarray(NOMINAL.arm.limits.qd_max_rad_s) * DT
SAFETY = NOMINAL.safety
finite = {"allow_nan": False, "allow_infinity": False}


def servo(rcm: np.ndarray = RCM) -> PivotServo:
    return PivotServo(rcm, Q_NOMINAL, NOMINAL, dt_s=DT)


def joint_path(s: PivotServo, ticks: int) -> list[np.ndarray]:
    """The joint setpoints the arm cascade makes of the servo's goals, tick by tick."""
    arm = ArmCascade(NOMINAL, DT)
    arm.reset(Q_NOMINAL)
    out = [arm.q_cmd.copy()]
    for _ in range(ticks):
        arm.follow(s.step())
        out.append(arm.advance())
    return out


def test_the_zero_pivot_at_the_nominal_depth_is_the_nominal_pose() -> None:
    """default_rcm is where the nominal pose's shaft enters: the servo starts at its zero pivot
    at the nominal depth, and that pivot needs no motion."""
    s = servo()
    np.testing.assert_allclose(s.cmd, [0.0, 0.0, NOMINAL.pivot.nominal_depth_m, 0.0], atol=1e-9)
    assert s.set_target([0.0, 0.0, NOMINAL.pivot.nominal_depth_m, 0.0]) == ""
    for _ in range(3 * IK_EVERY_TICKS):
        np.testing.assert_allclose(s.step(), Q_NOMINAL, atol=1e-6)
    assert s.last_refusal is None


@settings(max_examples=12, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(
    yaw=st.floats(-0.35, 0.35, **finite),
    pitch=st.floats(-0.3, 0.3, **finite),
    depth=st.floats(0.06, 0.15, **finite),
)
def test_a_reachable_pivot_is_reached_within_the_limits_through_the_rcm(
    yaw: float, pitch: float, depth: float
) -> None:
    """A pivot within the limits is taken unchanged (no limiting note) and never refused; the
    joint setpoints move each tick by at most qd_max * dt per joint, keep the shaft within 1 mm of
    the RCM all the way, and arrive at the inverse kinematics solution of eq. (14)-(17) in the
    time the pivot rate limits need (plus the joints' acceleration ramps)."""
    target = np.array([yaw, pitch, depth, 0.0])
    s = servo()
    assert s.set_target(target) == ""
    rate = np.array([SAFETY.pivot_rate_rad_s, SAFETY.pivot_rate_rad_s, SAFETY.insertion_rate_m_s, 1.0])
    need_s = float(np.max(np.abs(target - s.cmd) / rate))
    path = joint_path(s, round((need_s + 1.0) / DT))
    assert s.last_refusal is None
    steps = np.abs(np.diff(path, axis=0))
    assert np.all(steps <= MAX_STEP + 1e-12)
    worst = 0.0
    for q in path:
        fk = am.forward(q)
        worst = max(worst, pv.rcm_error_m(RCM, fk.p_base_tip, fk.R_base_tip))
    assert worst < 1e-3, worst
    sol = pv.solve(RCM, pv.PivotPose.from_array(target), NOMINAL, q_seed=s.q_goal)
    np.testing.assert_allclose(path[-1], sol.ik.joints_rad, atol=1e-6)
    fk = am.forward(path[-1])
    assert pv.rcm_error_m(RCM, fk.p_base_tip, fk.R_base_tip) < 1e-6


def test_step_returns_a_copy() -> None:
    """The returned joint goal is the caller's: changing it does not move the servo."""
    s = servo()
    s.set_target([0.2, 0.1, 0.1, 0.0])
    q = s.step()
    q[:] = 0.0
    assert not np.allclose(s.q_goal, 0.0)


def test_out_of_limits_setpoints_are_limited_and_the_note_names_the_limit_and_its_range() -> None:
    """yaw 1.0 rad is clamped to its range, depth 300 mm into the depth window, each named with
    the valid range; the target stays inside every limit."""
    s = servo()
    note = s.set_target([1.0, 0.0, 0.30, 0.0])
    lo, hi = NOMINAL.pivot.yaw_range_rad
    assert f"yaw 1.000 rad clamped to [{lo:.3f}, {hi:.3f}]" in note
    d_lo, d_hi = pv.depth_window_m()
    assert f"depth 300.0 mm clamped to [{d_lo * 1e3:.0f}, {d_hi * 1e3:.0f}] mm" in note
    assert s.target[0] == hi and s.target[2] == d_hi
    assert not pv.setpoint_violations(pv.PivotPose.from_array(s.target))
    note = s.set_target([0.0, -0.8, 0.10, 2.0])
    assert "pitch" in note and "roll" in note


def test_below_the_minimum_pivoting_depth_only_the_depth_follows() -> None:
    """Withdrawn to 20 mm (below the 45 mm pivoting minimum), a setpoint asking yaw and depth
    moves only the depth, and says so."""
    s = PivotServo(RCM, Q_NOMINAL, NOMINAL, dt_s=DT)
    s.set_target([0.0, 0.0, 0.02, 0.0])
    for _ in range(2000):
        s.step()
    assert abs(s.cmd[2] - 0.02) < 1e-9
    note = s.set_target([0.3, 0.0, 0.05, 0.0])
    assert "only the depth follows" in note
    assert s.target[0] == s.cmd[0] and s.target[2] == 0.05


def test_an_unreachable_setpoint_is_refused_and_the_servo_stops_at_the_last_good_solution() -> None:
    """The arm nearly stretched out (q1 -9.6, q2 12.6 deg), the RCM 100 mm back along the shaft:
    inserting 30 mm deeper leaves the arm's reach. The servo follows until the inverse kinematics
    fails, refuses with the solver's reason, and stops there: its setpoint and target go back to
    the last good solution's pivot, and the joint goal stays there, the shaft through the RCM."""
    q_start = np.radians([0.0, -9.6, 12.6, 0.0, -30.0, 0.0])
    fk = am.forward(q_start)
    rcm = fk.p_base_tip - 0.1 * am.shaft_axis(fk.R_base_tip)
    s = PivotServo(rcm, q_start, NOMINAL, dt_s=DT)
    assert s.set_target(s.cmd + np.array([0.0, 0.0, 0.03, 0.0])) == ""
    goals = []
    for _ in range(2000):
        goals.append(s.step())
        if s.refused is not None:
            break
    assert s.refused is not None and "reach" in s.refused.reason, s.refused
    assert s.cmd[2] > 0.1 + 1e-3, "it followed the insertion up to the boundary"
    np.testing.assert_allclose(s.target, s.cmd)
    stopped = s.q_goal.copy()
    for _ in range(3 * IK_EVERY_TICKS):  # re-solved where it is: still, to the solver's tolerance
        np.testing.assert_allclose(s.step(), stopped, atol=1e-4)
    assert s.refused is None
    last = am.forward(stopped)
    assert pv.rcm_error_m(rcm, last.p_base_tip, last.R_base_tip) < 1e-5
    np.testing.assert_allclose(s.cmd, s.pivot_of(stopped), atol=1e-9)


@pytest.mark.parametrize("every", [1, 10], ids=["1ms", "10ms"])
def test_rate_limited_setpoints_keep_the_shaft_through_the_rcm(every: int) -> None:
    """The pivot experiment's trajectory (15 deg, 0.2 Hz, depth 0.1 m, from rest at full speed),
    streamed every 1 or 10 ms: the joint setpoints the servo and the arm cascade hand to the joint
    controllers keep the shaft within 0.1 mm of the RCM and the joints within their speed limits
    (where they cannot follow, the pivot slows: the wrist near 15 deg of both yaw and pitch); once
    under way the setpoint follows the stream within 1 deg (it slows where the wrist cannot follow)."""
    s = servo()
    arm = ArmCascade(NOMINAL, DT)
    arm.reset(Q_NOMINAL)
    amp = math.radians(15.0)
    worst = lag = 0.0
    path = []
    for k in range(7500):
        t = k * DT
        w = amp * math.sin(2 * math.pi * 0.2 * t)
        if k % every == 0:
            assert s.set_target([w, w, 0.10, 0.0], t) == ""
        arm.follow(s.step())
        q = arm.advance()
        path.append(q)
        fk = am.forward(q)
        worst = max(worst, pv.rcm_error_m(RCM, fk.p_base_tip, fk.R_base_tip))
        if t > 5.0:  # the second period
            yaw = pv.pivot_from_tip(RCM, fk.p_base_tip, fk.R_base_tip).yaw_rad
            lag = max(lag, abs(yaw - w))
    assert worst < 1e-4, worst
    assert np.all(np.abs(np.diff(path, axis=0)) <= MAX_STEP + 1e-12)
    assert math.degrees(lag) < 1.0, math.degrees(lag)
