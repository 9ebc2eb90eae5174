"""The endoscope's camera-frame motion (robot/model/camera_frame.py): an input that says right, up or in
moves the tool tip right, up or away in the camera's picture, whatever the pose and the camera; the
default scope sees the tool; refused camera poses say what is valid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pneuma.robot.model import camera_frame as cf
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.params.endoscope import ENDOSCOPE

LIM = NOMINAL.pivot
RCM = np.array(pv.default_rcm())
STEP_RAD = 1e-4
"""A small input (0.0057 deg; as a key's 1 deg, to first order): the mapping is linear in it."""


@st.composite
def scene(draw: st.DrawFn) -> tuple[pv.PivotPose, cf.CameraPose]:
    """A pivot pose inside the limits and a camera 60-300 mm from the tip looking near it, from any
    side but the vertical (and not from inside the shaft's line)."""
    pose = pv.PivotPose(
        draw(st.floats(*LIM.yaw_range_rad)),
        draw(st.floats(*LIM.pitch_range_rad)),
        draw(st.floats(*LIM.depth_range_m)),
        draw(st.floats(*LIM.roll_range_rad)),
    )
    tip, _ = pv.tip_pose(RCM, pose)
    az, el = draw(st.floats(-math.pi, math.pi)), draw(st.floats(-1.2, 1.2))
    dist = draw(st.floats(0.06, 0.3))
    back = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    aim = np.array([draw(st.floats(-0.01, 0.01)) for _ in range(3)])
    cam = cf.CameraPose(tuple(tip + dist * back), tuple(tip + aim), math.radians(60))  # type: ignore[arg-type]
    return pose, cam


def moved(pose: pv.PivotPose, command: list[float], cam: cf.CameraPose) -> tuple[np.ndarray, np.ndarray]:
    """The tip in the camera's frame before and after the command mapped into the camera frame."""
    delta = cf.in_camera_frame(command, pose, cam.R_base_cam, LIM.depth_range_m[0])
    after = pv.PivotPose.from_array(pose.as_array() + np.array(delta))
    R = cam.R_base_cam
    p0 = R.T @ (pv.tip_pose(RCM, pose)[0] - np.array(cam.position_m))
    p1 = R.T @ (pv.tip_pose(RCM, after)[0] - np.array(cam.position_m))
    return p0, p1


@settings(max_examples=150, deadline=None)
@given(scene(), st.sampled_from([1.0, -1.0]))
def test_screen_right_moves_the_tip_right_in_the_picture(s, sign):
    """Right on the screen (the right arrow key and the stick right send -yaw) moves the tip's image
    right and not up or down; left, left. Projected before and after with the camera's pose."""
    pose, cam = s
    before = cf.project(cam, pv.tip_pose(RCM, pose)[0])
    assume(before is not None)
    p0, p1 = moved(pose, [-sign * STEP_RAD, 0.0, 0.0, 0.0], cam)
    u0, v0 = p0[0] / p0[2], -p0[1] / p0[2]
    assert (u0, v0) == pytest.approx(before)
    u1, v1 = p1[0] / p1[2], -p1[1] / p1[2]
    assert sign * (u1 - u0) > 0.0, (pose, cam, u0, u1)
    assert abs(v1 - v0) < 0.02 * abs(u1 - u0), (v0, v1)
    # and the tip moved by the key's arc, D x step, along the camera's right
    expected = sign * max(pose.depth_m, LIM.depth_range_m[0]) * STEP_RAD
    np.testing.assert_allclose(p1 - p0, [expected, 0.0, 0.0], atol=1e-3 * abs(expected))


@settings(max_examples=150, deadline=None)
@given(scene(), st.sampled_from([1.0, -1.0]))
def test_screen_up_and_in_move_the_tip_up_and_away_in_the_picture(s, sign):
    """Up (+pitch from the up arrow or the stick up) moves the tip's image up; in (+depth) moves the
    tip away from the camera along its view, its image where it was."""
    pose, cam = s
    p0, p1 = moved(pose, [0.0, sign * STEP_RAD, 0.0, 0.0], cam)
    assert sign * (-p1[1] + p0[1]) > 0.0 and abs(p1[0] - p0[0]) < 1e-3 * abs(p1[1] - p0[1])
    step_m = 1e-5
    p0, p1 = moved(pose, [0.0, 0.0, sign * step_m, 0.0], cam)
    np.testing.assert_allclose(p1 - p0, [0.0, 0.0, sign * step_m], atol=1e-3 * step_m)


def test_limits_scale_the_whole_command_so_its_direction_holds():
    """A mapped rate past a speed limit is scaled down whole, not clipped per axis."""
    pose = pv.PivotPose(0.2, -0.1, 0.1, 0.0)
    cam = cf.default_endoscope(RCM)
    free = cf.in_camera_frame([-0.5, 0.3, 0.02, 0.1], pose, cam.R_base_cam, 0.045)
    tops = [0.2, 0.2, 0.05, 0.2]
    held = cf.in_camera_frame([-0.5, 0.3, 0.02, 0.1], pose, cam.R_base_cam, 0.045, tops)
    assert all(abs(v) <= t + 1e-12 for v, t in zip(held, tops, strict=True))
    assert max(abs(v) / t for v, t in zip(held, tops, strict=True)) == pytest.approx(1.0)
    k = held[0] / free[0]
    assert 0 < k < 1 and held == pytest.approx([k * v for v in free])


def test_the_default_scope_sees_the_tool_from_beside_the_trocar():
    """The default endoscope sits beside the RCM, looks along the insertion direction, and has the
    tool's tip in its picture over the pivot box at the nominal depth."""
    cam = cf.default_endoscope(RCM)
    assert cf.endoscope_violations(cam, RCM) == []
    assert float(cam.direction @ np.array([0.0, 1.0, 0.0])) > 0.8  # along the insertion axis
    half = math.tan(cam.fov_rad / 2)
    for yaw in LIM.yaw_range_rad:
        for pitch in (LIM.pitch_range_rad[0], 0.0, LIM.pitch_range_rad[1]):
            tip, _ = pv.tip_pose(RCM, pv.PivotPose(0.5 * yaw, 0.5 * pitch, LIM.nominal_depth_m))
            seen = cf.project(cam, tip)
            assert seen is not None and abs(seen[1]) < half and abs(seen[0]) < 1.5 * half, (yaw, pitch, seen)


def offset_camera(at: list[float], looks_at: list[float], fov_deg: float = 60.0) -> cf.CameraPose:
    """A camera placed and aimed by offsets from the RCM."""
    p, q = RCM + np.array(at), RCM + np.array(looks_at)
    return cf.CameraPose((p[0], p[1], p[2]), (q[0], q[1], q[2]), math.radians(fov_deg))


def test_an_endoscope_pose_out_of_range_is_refused_with_the_valid_range():
    (why,) = cf.endoscope_violations(offset_camera([1.0, 0, 0], [1.0, 0.1, 0]), RCM)
    assert "1000 mm from the RCM" in why and f"within {1e3 * ENDOSCOPE.max_from_rcm_m:.0f} mm" in why
    (why,) = cf.endoscope_violations(offset_camera([0, 0, 0.1], [0, 0, 0]), RCM)
    assert "0.0 deg from the vertical: valid is at least 10 deg" in why
    (why,) = cf.endoscope_violations(offset_camera([0.05, 0, 0], [0.05, 0.1, 0], 150.0), RCM)
    assert "fov_rad 2.618 (150.0 deg) outside [0.349, 1.745] rad (20 to 100 deg)" in why
    (why,) = cf.endoscope_violations(offset_camera([0.05, 0, 0], [0.05, 0.001, 0]), RCM)
    assert "look_at_m is 1 mm from position_m: valid is 20 to 500 mm" in why
    with pytest.raises(ValueError, match="no picture up"):
        cf.look_rotation(np.zeros(3), np.array([0.0, 0.0, -1.0]))
