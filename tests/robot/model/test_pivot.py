"""Tests of pneuma.robot.model.pivot: the virtual RCM of seed 002 (eq. (14)-(17), (34)-(35))."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _reference import Rx, Ry, Rz, arm_fk
from hypothesis import assume, given
from hypothesis import strategies as st
from pneuma.robot.model import arm, pivot
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.pivot import PivotPose

PV = NOMINAL.pivot
RCM = pivot.default_rcm()


def within(rng) -> st.SearchStrategy[float]:
    return st.floats(rng[0], rng[1], allow_nan=False, allow_infinity=False)


pivot_poses = st.builds(
    PivotPose,
    yaw_rad=within(PV.yaw_range_rad),
    pitch_rad=within(PV.pitch_range_rad),
    depth_m=within(PV.depth_range_m),
    roll_rad=within(PV.roll_range_rad),
)
"""Pivot poses within the PivotParams ranges (the cone is filtered in the tests)."""

any_angle = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)


def shaft_direction(yaw: float, pitch: float) -> np.ndarray:
    """Rz(yaw) Rx(pitch) [0 1 0]' (roll turns about the shaft itself, so it does not enter)."""
    return np.array([-math.sin(yaw) * math.cos(pitch), math.cos(yaw) * math.cos(pitch), math.sin(pitch)])


@given(pose=pivot_poses)
def test_solve_within_limits_is_reachable_and_pivots_about_the_rcm(pose):
    """Every pivot pose within the limits and the cone about default_rcm() is reachable; the arm's
    FK of the solved joints puts the shaft line through the RCM (< 1 um) and reads back the
    commanded yaw, pitch, depth and roll (< 1e-6)."""
    assume(not pivot.pivot_limit_violations(pose))
    sol = pivot.solve(RCM, pose)
    assert sol.reachable, sol.reason
    assert sol.reason == ""
    assert sol.ik.residual_m < 1e-6
    fk = arm.forward(sol.ik.joints_rad)
    assert pivot.rcm_error_m(RCM, fk.p_base_tip, fk.R_base_tip) < 1e-6
    back = pivot.pivot_from_tip(RCM, fk.p_base_tip, fk.R_base_tip)
    np.testing.assert_allclose(back.as_array(), pose.as_array(), atol=1e-6)


def test_tip_pose_at_zero_pivot_has_the_shaft_along_y():
    """At yaw = pitch = roll = 0 the tool frame is the base frame and the tip is D along +y."""
    p, R = pivot.tip_pose(RCM, PivotPose(0.0, 0.0, 0.1, 0.0))
    np.testing.assert_allclose(R, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(p, RCM + np.array([0.0, 0.1, 0.0]), atol=1e-15)


@given(yaw=any_angle, pitch=st.floats(-1.5, 1.5), roll=any_angle, depth=st.floats(0.0, 0.3))
def test_tip_pose_is_eq_14_to_17(yaw, pitch, roll, depth):
    """R_t = Rz(yaw) Rx(pitch) Ry(roll) and P_t = P_rcm + R_t [0 D 0]' (eq. (14), (16), (17))."""
    p, R = pivot.tip_pose(RCM, PivotPose(yaw, pitch, depth, roll))
    R_ref = Rz(yaw) @ Rx(pitch) @ Ry(roll)
    np.testing.assert_allclose(R, R_ref, atol=1e-12)
    np.testing.assert_allclose(p, RCM + depth * shaft_direction(yaw, pitch), atol=1e-12)


@given(yaw=st.floats(-3.0, 3.0), pitch=st.floats(-1.5, 1.5), roll=any_angle)
def test_eq_34_35_read_back_yaw_and_pitch_for_any_roll(yaw, pitch, roll):
    """psi = atan2(-R(1,2), R(2,2)), theta = asin R(3,2) recover the commanded yaw and pitch
    whatever the roll; pivot_from_tip also recovers the roll and the depth."""
    depth = 0.12
    p, R = pivot.tip_pose(RCM, PivotPose(yaw, pitch, depth, roll))
    # eq. (34)-(35) evaluated here on the test's own matrix (1-based indices in the paper)
    R_ref = Rz(yaw) @ Rx(pitch) @ Ry(roll)
    assert math.atan2(-R_ref[0, 1], R_ref[1, 1]) == pytest.approx(yaw, abs=1e-9)
    assert math.asin(R_ref[2, 1]) == pytest.approx(pitch, abs=1e-9)
    back = pivot.pivot_from_tip(RCM, p, R)
    assert back.yaw_rad == pytest.approx(yaw, abs=1e-9)
    assert back.pitch_rad == pytest.approx(pitch, abs=1e-9)
    assert back.depth_m == pytest.approx(depth, abs=1e-12)
    # roll is an angle: compare on the circle
    assert abs(math.remainder(back.roll_rad - roll, 2 * math.pi)) < 1e-9


@pytest.mark.parametrize(
    ("pose", "word"),
    [
        (PivotPose(0.0, 0.0, 0.01, 0.0), "depth"),
        (PivotPose(0.0, 0.0, 0.5, 0.0), "depth"),
        (PivotPose(1.0, 0.0, 0.1, 0.0), "yaw"),
        (PivotPose(0.0, -1.0, 0.1, 0.0), "pitch"),
        (PivotPose(0.0, 0.0, 0.1, 2.0), "roll"),
        (PivotPose(math.radians(28), math.radians(17), 0.1, 0.0), "cone"),
    ],
)
def test_out_of_range_pose_names_the_limit_and_is_unreachable(pose, word):
    """A pose outside a pivot limit gives a violation naming that limit, and solve() says it is not
    reachable with that limit in its reason (even where the arm itself could reach it)."""
    violations = pivot.pivot_limit_violations(pose)
    assert violations
    assert word in violations[0]  # the range checks come first, the cone last
    if word == "cone":
        assert len(violations) == 1  # 29 and 24 deg are inside the yaw and pitch ranges
    sol = pivot.solve(RCM, pose)
    assert not sol.reachable
    assert word in sol.reason


def test_cone_angle_is_angle_from_the_zero_pivot_axis():
    """cone_angle_rad is the angle between the shaft direction and +y."""
    for yaw, pitch in [(0.3, -0.2), (-0.5, 0.4), (0.0, 0.0)]:
        expected = math.acos(np.clip(shaft_direction(yaw, pitch) @ np.array([0.0, 1.0, 0.0]), -1, 1))
        assert pivot.cone_angle_rad(PivotPose(yaw, pitch, 0.1)) == pytest.approx(expected, abs=1e-12)


def test_default_rcm_is_nominal_tip_minus_nominal_depth_along_the_shaft(nominal_params):
    """default_rcm = P_t(nominal joints) - D_nominal * shaft axis, by the test's own eq. (1)-(2); at
    the nominal joints the shaft is horizontal along +y (the zero pivot)."""
    g, pv = nominal_params.arm.geometry, nominal_params.pivot
    tip, R, _, _ = arm_fk(pv.nominal_joints_rad, g.L1_m, g.L2_m, g.l2_m, g.Lt_m)
    np.testing.assert_allclose(R[:, 1], [0.0, 1.0, 0.0], atol=1e-12)
    expected = tip - pv.nominal_depth_m * R[:, 1]
    np.testing.assert_allclose(pivot.default_rcm(nominal_params), expected, atol=1e-12)
    np.testing.assert_allclose(pivot.default_rcm(), expected, atol=1e-12)


def test_pivot_pose_array_round_trip_and_length_check():
    """PivotPose.from_array(as_array()) is the identity; a wrong number of values raises."""
    pose = PivotPose(0.1, -0.2, 0.07, 0.3)
    assert PivotPose.from_array(pose.as_array()) == pose
    with pytest.raises(ValueError, match="yaw, pitch, depth, roll"):
        PivotPose.from_array([0.1, 0.2, 0.3])


@given(
    p_rcm=st.tuples(*(st.floats(-1, 1) for _ in range(3))).map(np.array),
    yaw=any_angle,
    pitch=st.floats(-1.5, 1.5),
    offset=st.floats(-0.5, 0.5),
)
def test_rcm_error_is_distance_from_the_shaft_line(p_rcm, yaw, pitch, offset):
    """A tip anywhere on the line through the RCM along the shaft has zero RCM error; moving the tip
    sideways by s (perpendicular to the shaft) gives an error of |s|."""
    _, R = pivot.tip_pose(p_rcm, PivotPose(yaw, pitch, 0.1, 0.0))
    axis = R[:, 1]
    on_line = p_rcm + offset * axis
    assert pivot.rcm_error_m(p_rcm, on_line, R) < 1e-12
    side = R[:, 0]
    assert pivot.rcm_error_m(p_rcm, on_line + 0.01 * side, R) == pytest.approx(0.01, abs=1e-12)
