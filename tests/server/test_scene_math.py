"""The console's pure geometry: the draggable target's pivot, the clamp into the pivot box and cone,
the URDF joint mapping, the cone mesh and the quaternion the scene reads."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.rotations import quat_wxyz, rot_seq
from pneuma.server.console import clamp_pivot
from pneuma.server.panel import pivot_from_point
from pneuma.server.scene import cone_mesh, quat_to_matrix, urdf_cfg

LIM = NOMINAL.pivot
RCM = np.array(pv.default_rcm())
angles = st.floats(-1.5, 1.5)


@given(
    yaw=st.floats(*LIM.yaw_range_rad),
    pitch=st.floats(*LIM.pitch_range_rad),
    depth=st.floats(0.01, 0.3),
    roll=st.floats(-1.0, 1.0),
)
def test_the_target_point_gives_back_the_pivot_that_put_the_tip_there(yaw, pitch, depth, roll):
    """pivot_from_point inverts tip_pose (seed 002 eq. (14)-(16)) for the yaw, pitch and depth."""
    tip, _ = pv.tip_pose(RCM, pv.PivotPose(yaw, pitch, depth, roll))
    got = pivot_from_point(RCM, tip, roll)
    np.testing.assert_allclose(got, [yaw, pitch, depth, roll], atol=1e-9)


@given(yaw=angles, pitch=angles, depth=st.floats(-0.5, 0.5), roll=st.floats(-3.0, 3.0))
def test_clamped_pivots_lie_in_the_box_and_the_cone(yaw, pitch, depth, roll):
    """Whatever the operator drags to, the clamped setpoint is inside every pivot limit (depth may
    be as shallow as the depth window's withdrawn end) and an allowed pose is left unchanged."""
    out = clamp_pivot([yaw, pitch, depth, roll], LIM)
    assert LIM.yaw_range_rad[0] <= out[0] <= LIM.yaw_range_rad[1]
    assert LIM.pitch_range_rad[0] <= out[1] <= LIM.pitch_range_rad[1]
    assert LIM.withdrawn_depth_m <= out[2] <= LIM.depth_range_m[1]
    assert LIM.roll_range_rad[0] <= out[3] <= LIM.roll_range_rad[1]
    assert pv.cone_angle_rad(pv.PivotPose(*out)) <= LIM.cone_half_angle_rad
    inside = pv.PivotPose(*out)
    assert not pv.setpoint_violations(inside, LIM)
    assert clamp_pivot(out, LIM) == out


def test_urdf_configuration_maps_the_forceps_angles_to_the_jaws():
    """The pitch link is q1; the jaws open symmetrically about q2 by q3 (seed 000 eq. (1))."""
    names = ("q0", "q1", "q2", "q3", "q4", "q5", "forceps_phi1", "forceps_phi_gL", "forceps_phi_gR")
    cfg = urdf_cfg(names, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [0.7, 0.2, 0.4])
    np.testing.assert_allclose(cfg, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.4, 0.0])


@given(a=angles, b=angles, c=angles)
def test_the_scene_reads_the_published_quaternion_as_its_rotation(a, b, c):
    R = rot_seq("ZXY", [a, b, c])
    np.testing.assert_allclose(quat_to_matrix(list(quat_wxyz(R))), R, atol=1e-12)


def test_the_cone_mesh_opens_along_the_zero_pivot_axis_at_the_cone_angle():
    v, f = cone_mesh(math.radians(30), 0.12, n=16)
    assert tuple(v[0]) == (0.0, 0.0, 0.0) and f.shape == (16, 3)
    rim = v[1:]
    np.testing.assert_allclose(rim[:, 1], 0.12, rtol=1e-6)
    half = np.degrees(np.arctan2(np.hypot(rim[:, 0], rim[:, 2]), rim[:, 1]))
    np.testing.assert_allclose(half, 30.0, rtol=1e-5)
