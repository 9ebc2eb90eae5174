"""Tests of pneuma.robot.model.urdf: the generated URDF agrees with the kinematic model."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import yourdfpy
from _reference import Rx, Rz
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.model import arm
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.urdf import ARM_JOINTS, FORCEPS_JOINTS, build_urdf

LIM = NOMINAL.arm.limits
FP = NOMINAL.forceps
finite = {"allow_nan": False, "allow_infinity": False}
URDF_DIGITS_TOL = 1e-8
"""The URDF writes numbers with 9 significant digits, so limits like pi/2 round by < 5e-9."""


URDF_TEXT = build_urdf()
TRIMESH_EPS = 1e-8
"""yourdfpy's scene graph (trimesh) works to 1e-8: it skips a joint update whose matrix is within
1e-8 of the current one, and when composing a path it drops every edge matrix within 1e-8 of the
identity. So a joint turned by less than 1e-8 rad about a zero-offset origin reads back as 0.
The configuration strategies below therefore draw angles that are 0 exactly or at least 1e-6 rad,
and set_cfg goes through a far configuration first, so the 1e-9 comparisons test the URDF's
structure and not trimesh's rounding."""


def load_urdf() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(URDF_TEXT), load_meshes=False)


@pytest.fixture(scope="module")
def urdf() -> yourdfpy.URDF:
    return load_urdf()


def set_cfg(urdf: yourdfpy.URDF, cfg: np.ndarray) -> None:
    """update_cfg that always takes effect (every joint moves by 1 rad, far beyond TRIMESH_EPS)."""
    urdf.update_cfg(np.asarray(cfg) + 1.0)
    urdf.update_cfg(np.asarray(cfg))


def angle(lo: float, hi: float) -> st.SearchStrategy[float]:
    """An angle in [lo, hi] that is 0 exactly or at least 1e-6 rad from it (see TRIMESH_EPS)."""
    return st.floats(lo, hi, **finite).map(lambda v: 0.0 if abs(v) < 1e-6 else v)


arm_joints = st.tuples(*(angle(LIM.q_min_rad[i], LIM.q_max_rad[i]) for i in range(6))).map(np.array)
forceps_angles = st.tuples(angle(-1.5, 1.5), angle(-2.0, 2.0), angle(-2.0, 2.0)).map(np.array)


def test_actuated_joints_in_order(urdf):
    """Actuated joints are q0..q5 then forceps_phi1, forceps_phi_gL, forceps_phi_gR (the mimic
    q2_pulley and the fixed tool_tip_mount are not actuated)."""
    expected = ["q0", "q1", "q2", "q3", "q4", "q5", "forceps_phi1", "forceps_phi_gL", "forceps_phi_gR"]
    assert list(urdf.actuated_joint_names) == expected
    assert list(ARM_JOINTS + FORCEPS_JOINTS) == expected


def test_root_link_is_base_and_tool_tip_exists(urdf):
    """The tree's root is `base` (the frame RCMs are given in) and it has a `tool_tip` link."""
    assert urdf.base_link == "base"
    assert "tool_tip" in urdf.link_map
    assert urdf.joint_map["tool_tip_mount"].type == "fixed"


def test_timing_pulley_is_a_mimic_of_q1(urdf):
    """q2_pulley mimics q1 with multiplier -1, so the forearm angle is q1 - q1 + q2 = q2."""
    mimic = urdf.joint_map["q2_pulley"].mimic
    assert mimic is not None
    assert mimic.joint == "q1"
    assert mimic.multiplier == -1.0
    assert mimic.offset == 0.0


@given(q=arm_joints, phi=forceps_angles)
def test_tool_tip_transform_equals_forward_kinematics(urdf, q, phi):
    """For any arm joints (and any forceps angles, which must not move tool_tip), the URDF pose of
    tool_tip in base equals arm.forward(q) to 1e-9, and its +y axis is the shaft: the direction from
    the wrist (instrument origin) to the tip, Lt away."""
    set_cfg(urdf, np.concatenate([q, phi]))
    T = urdf.get_transform("tool_tip", "base")
    pose = arm.forward(q)
    np.testing.assert_allclose(T[:3, 3], pose.p_base_tip, atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], pose.R_base_tip, atol=1e-9)
    T_wrist = urdf.get_transform("instrument", "base")
    np.testing.assert_allclose(T_wrist[:3, 3], pose.p_base_wrist, atol=1e-9)
    shaft = T[:3, 3] - T_wrist[:3, 3]
    assert np.linalg.norm(shaft) == pytest.approx(NOMINAL.arm.geometry.Lt_m, abs=1e-9)
    np.testing.assert_allclose(T[:3, 1], shaft / np.linalg.norm(shaft), atol=1e-9)
    np.testing.assert_allclose(T[:3, 1], arm.shaft_axis(pose.R_base_tip), atol=1e-9)


@given(phi=forceps_angles)
def test_forceps_links_move_as_phi(urdf, phi):
    """forceps_link1 turns by phi1 about x of the instrument, at l1 + l2 short of the tool tip; each
    jaw turns by its own phi_g about z of link 1, l1 further along the shaft."""
    set_cfg(urdf, np.concatenate([np.zeros(6), phi]))
    shaft_len = NOMINAL.arm.geometry.Lt_m - FP.l1_m - FP.l2_m
    T1 = urdf.get_transform("forceps_link1", "instrument")
    np.testing.assert_allclose(T1[:3, :3], Rx(phi[0]), atol=1e-12)
    np.testing.assert_allclose(T1[:3, 3], [0.0, shaft_len, 0.0], atol=1e-12)
    for name, angle in (("forceps_jaw_left", phi[1]), ("forceps_jaw_right", phi[2])):
        Tj = urdf.get_transform(name, "forceps_link1")
        np.testing.assert_allclose(Tj[:3, :3], Rz(angle), atol=1e-12)
        np.testing.assert_allclose(Tj[:3, 3], [0.0, FP.l1_m, 0.0], atol=1e-12)


def test_arm_joint_limits_equal_arm_limits(urdf):
    """Each q_i's URDF limit is [q_min_rad[i], q_max_rad[i]] and its velocity qd_max_rad_s[i]
    (to the 9 significant digits the URDF is written with)."""
    for i, name in enumerate(ARM_JOINTS):
        lim = urdf.joint_map[name].limit
        assert lim.lower == pytest.approx(LIM.q_min_rad[i], abs=URDF_DIGITS_TOL)
        assert lim.upper == pytest.approx(LIM.q_max_rad[i], abs=URDF_DIGITS_TOL)
        assert lim.velocity == pytest.approx(LIM.qd_max_rad_s[i], abs=URDF_DIGITS_TOL)


def test_forceps_joint_limits(urdf):
    """phi1 has the q1 range; each finger phi_g = q2 +/- q3/2 spans the q2 range widened by half the
    maximum opening."""
    lim = urdf.joint_map["forceps_phi1"].limit
    assert lim.lower == pytest.approx(FP.q_min_rad[0], abs=URDF_DIGITS_TOL)
    assert lim.upper == pytest.approx(FP.q_max_rad[0], abs=URDF_DIGITS_TOL)
    half = FP.q_max_rad[2] / 2
    for name in ("forceps_phi_gL", "forceps_phi_gR"):
        lim = urdf.joint_map[name].limit
        assert lim.lower == pytest.approx(FP.q_min_rad[1] - half, abs=URDF_DIGITS_TOL)
        assert lim.upper == pytest.approx(FP.q_max_rad[1] + half, abs=URDF_DIGITS_TOL)


def test_zero_configuration_tip(urdf):
    """At zero joints tool_tip is at (0, L1 + L2 + Lt, -l2) with the base orientation."""
    set_cfg(urdf, np.zeros(9))
    T = urdf.get_transform("tool_tip", "base")
    g = NOMINAL.arm.geometry
    np.testing.assert_allclose(T[:3, 3], [0.0, g.L1_m + g.L2_m + g.Lt_m, -g.l2_m], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(T[:3, :3]), 1.0)
