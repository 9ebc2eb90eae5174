"""The pivot servo (seed 002 section 2.3, 4.3): pivot setpoints become rate-limited joint setpoints
about the registered RCM; out-of-limits setpoints are refused and the last good goal is kept."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.control.pivot import PivotRefusal, PivotServo
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL

RCM = pv.default_rcm()
Q_NOMINAL = np.array(NOMINAL.pivot.nominal_joints_rad)
DT = 1e-3
MAX_STEP = np.asarray(NOMINAL.arm.limits.qd_max_rad_s) * DT
finite = {"allow_nan": False, "allow_infinity": False}


def servo() -> PivotServo:
    return PivotServo(RCM, Q_NOMINAL, NOMINAL, dt_s=DT)


def run_to_goal(s: PivotServo, ticks: int) -> list[np.ndarray]:
    out = [s.q_cmd.copy()]
    for _ in range(ticks):
        out.append(s.step())
    return out


def test_the_zero_pivot_at_the_nominal_depth_is_the_nominal_pose() -> None:
    """default_rcm is where the nominal pose's shaft enters: its zero pivot needs no motion."""
    s = servo()
    assert s.set_pivot(pv.PivotPose(0.0, 0.0, NOMINAL.pivot.nominal_depth_m)) is None
    np.testing.assert_allclose(s.q_goal, Q_NOMINAL, atol=1e-6)


@given(
    yaw=st.floats(-0.35, 0.35, **finite),
    pitch=st.floats(-0.3, 0.3, **finite),
    depth=st.floats(0.06, 0.15, **finite),
)
def test_a_reachable_pivot_is_approached_within_the_joint_velocity_limits(
    yaw: float, pitch: float, depth: float
) -> None:
    """A pivot within the limits is accepted (no refusal); each tick the commanded joints move by
    at most qd_max * dt per joint, never away from the goal, and they arrive at the IK solution of
    eq. (14)-(17), whose shaft passes through the RCM."""
    pose = pv.PivotPose(yaw, pitch, depth, 0.0)
    s = servo()
    assert s.set_pivot(pose) is None
    assert s.last_refusal is None
    goal = s.q_goal.copy()
    sol = pv.solve(RCM, pose, NOMINAL, q_seed=Q_NOMINAL)
    np.testing.assert_allclose(goal, sol.ik.joints_rad, atol=1e-9)
    fk = am.forward(goal)
    assert pv.rcm_error_m(RCM, fk.p_base_tip, fk.R_base_tip) < 1e-6

    ticks = int(np.max(np.ceil(np.abs(goal - Q_NOMINAL) / MAX_STEP))) + 2
    traj = run_to_goal(s, ticks)
    steps = np.abs(np.diff(traj, axis=0))
    assert np.all(steps <= MAX_STEP + 1e-12)
    dist = np.abs(np.array(traj) - goal)
    assert np.all(np.diff(dist, axis=0) <= 1e-12), "every joint closes on its goal"
    np.testing.assert_allclose(traj[-1], goal, atol=1e-12)
    # the slowest joint takes as long as its distance at its speed limit, no longer
    far = int(np.argmax(np.abs(goal - Q_NOMINAL) / MAX_STEP))
    needed = abs(goal[far] - Q_NOMINAL[far]) / MAX_STEP[far]
    arrived = int(np.argmax(dist[:, far] < 1e-12))
    assert arrived == math.ceil(needed - 1e-9)


def test_step_returns_a_copy() -> None:
    """The returned setpoint is the caller's: changing it does not move the servo."""
    s = servo()
    s.set_pivot(pv.PivotPose(0.2, 0.1, 0.1))
    q = s.step()
    q[:] = 0.0
    assert not np.allclose(s.q_cmd, 0.0)


@pytest.mark.parametrize(
    ("pose", "names"),
    [
        (pv.PivotPose(0.0, 0.0, 0.01), ("depth",)),
        (pv.PivotPose(1.0, 0.0, 0.10), ("yaw",)),
        (pv.PivotPose(0.0, -0.8, 0.10), ("pitch",)),
        (pv.PivotPose(0.0, 0.0, 0.10, 2.0), ("roll",)),
        (pv.PivotPose(0.0, 0.0, 0.30), ("depth",)),
    ],
)
def test_an_out_of_limits_pivot_is_refused_and_the_goal_kept(
    pose: pv.PivotPose, names: tuple[str, ...]
) -> None:
    """A pivot outside the PivotParams ranges is refused with a reason naming the limit broken; the
    goal (and the servo's motion toward it) is the previous good one."""
    s = servo()
    good = pv.PivotPose(0.1, -0.05, 0.11)
    assert s.set_pivot(good) is None
    goal_before = s.q_goal.copy()
    s.step()
    refusal = s.set_pivot(pose)
    assert isinstance(refusal, PivotRefusal)
    assert refusal.pivot == pose
    assert s.last_refusal is refusal
    for name in names:
        assert name in refusal.reason
    np.testing.assert_array_equal(s.q_goal, goal_before)
    q_before = s.q_cmd.copy()
    q_next = s.step()
    assert np.all(np.abs(q_next - goal_before) <= np.abs(q_before - goal_before) + 1e-15)


def test_refusal_states_the_valid_range() -> None:
    """The depth refusal quotes the value and the allowed range in mm; the yaw one in degrees."""
    s = servo()
    depth = s.set_pivot(pv.PivotPose(0.0, 0.0, 0.01))
    assert depth is not None
    lo, hi = NOMINAL.pivot.depth_range_m
    assert "10.0 mm" in depth.reason
    assert f"[{lo * 1000:.0f}, {hi * 1000:.0f}] mm" in depth.reason
    yaw = s.set_pivot(pv.PivotPose(1.0, 0.0, 0.1))
    assert yaw is not None
    assert f"{math.degrees(1.0):.2f} deg" in yaw.reason


def test_refusal_before_any_goal_keeps_the_start() -> None:
    """Refused first setpoint: the servo holds the joints it started at."""
    s = servo()
    assert s.set_pivot(pv.PivotPose(0.0, 0.0, 0.01)) is not None
    np.testing.assert_array_equal(s.q_goal, Q_NOMINAL)
    for _ in range(5):
        np.testing.assert_array_equal(s.step(), Q_NOMINAL)


def test_rate_limited_setpoints_keep_the_shaft_through_the_rcm() -> None:
    """The pivot experiment's trajectory (15 deg, 0.2 Hz, depth 0.1 m): the setpoints the servo hands
    to the joint controllers, rate-limited or not, keep the shaft within 1 mm of the RCM."""
    s = servo()
    amp = math.radians(15.0)
    worst = 0.0
    for k in range(2500):
        w = amp * math.sin(2 * math.pi * 0.2 * k * DT)
        assert s.set_pivot(pv.PivotPose(w, w, 0.10, 0.0)) is None
        fk = am.forward(s.step())
        worst = max(worst, pv.rcm_error_m(RCM, fk.p_base_tip, fk.R_base_tip))
    assert worst < 1e-3
