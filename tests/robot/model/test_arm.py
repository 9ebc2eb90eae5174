"""Tests of pneuma.robot.model.arm: the 6-DOF arm of seed 002 (kinematics eq. (1)-(10), statics
eq. (11)-(13), (18)-(19), yaw inertia eq. (26) / Table 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _reference import Rx, Ry, Rz, arm_fk, central_difference, rotation_angle
from hypothesis import assume, example, given
from hypothesis import strategies as st
from pneuma.robot.model import arm
from pneuma.robot.model.params import NOMINAL

LIM = NOMINAL.arm.limits
GEO = NOMINAL.arm.geometry
Q_MIN = np.asarray(LIM.q_min_rad)
Q_MAX = np.asarray(LIM.q_max_rad)


def joint(i: int) -> st.SearchStrategy[float]:
    """q_i within its limits, the limits themselves drawn often (a pose at a limit is reachable)."""
    inside = st.floats(Q_MIN[i], Q_MAX[i], allow_nan=False, allow_infinity=False)
    return st.one_of(st.sampled_from([float(Q_MIN[i]), float(Q_MAX[i])]), inside)


joints_within_limits = st.tuples(*(joint(i) for i in range(6))).map(np.array)
"""Any joint vector within ArmLimits (boundaries included)."""

AT_LIMITS = [
    np.array([0.0, 0.0, 0.0, 0.0, Q_MIN[4], 0.0]),  # q4 at -85 deg
    np.array([0.0, 0.0, 0.3, 0.2, 0.5, Q_MAX[5]]),  # q5 at +150 deg
    np.array([Q_MAX[0], -0.8, 0.4, Q_MIN[3], Q_MAX[4], Q_MIN[5]]),  # q0, q3, q4, q5 at limits
]
"""Poses made by joints exactly at their limits: the IK once rejected these by round-off."""

CORNER = np.array([Q_MIN[0], Q_MIN[1], Q_MAX[2], Q_MIN[3], Q_MIN[4], Q_MIN[5]])
"""Every joint at a limit, q1 and q2 included: the closed-form q1/q2 falls outside its limit by
round-off, and a bounded re-solve used to leave the wrist 1e-10 rad beyond its own limits."""


def reference_fk(q):
    return arm_fk(q, GEO.L1_m, GEO.L2_m, GEO.l2_m, GEO.Lt_m)


# ------------------------------------------------------------------------------ (a) IK round trip
@given(q=joints_within_limits)
@example(q=AT_LIMITS[0])
@example(q=AT_LIMITS[1])
@example(q=AT_LIMITS[2])
@example(q=CORNER)
def test_inverse_of_forward_reproduces_the_pose(q):
    """For joints within the limits away from the wrist singularity, inverse(forward(q)) seeded at q
    is reachable, with residual < 1 um, and its joints reproduce the pose (1 um, 1 urad)."""
    assume(abs(math.sin(q[4])) > 0.05)
    pose = arm.forward(q)
    ik = arm.inverse(pose.p_base_tip, pose.R_base_tip, q_seed=q)
    assert ik.reachable, ik.reason
    assert ik.reason == ""
    assert ik.residual_m < 1e-6
    assert not arm.limit_violations(ik.joints_rad)
    back = arm.forward(ik.joints_rad)
    assert np.linalg.norm(back.p_base_tip - pose.p_base_tip) < 1e-6
    assert rotation_angle(back.R_base_tip, pose.R_base_tip) < 1e-6


@given(q=joints_within_limits)
@example(q=AT_LIMITS[0])
@example(q=AT_LIMITS[1])
@example(q=AT_LIMITS[2])
@example(q=CORNER)
def test_inverse_seeded_at_the_solution_returns_the_seed(q):
    """Seeded with the joints that produced the pose, the IK returns those joints (the nearest valid
    solution to the seed is the seed itself), away from the wrist singularity."""
    assume(abs(math.sin(q[4])) > 0.05)
    pose = arm.forward(q)
    ik = arm.inverse(pose.p_base_tip, pose.R_base_tip, q_seed=q)
    np.testing.assert_allclose(ik.joints_rad, q, atol=1e-6)


def test_pose_with_q1_q2_and_wrist_at_limits_is_reachable():
    """A pose made by joints all exactly at their limits (q1, q2 included) is reachable."""
    pose = arm.forward(CORNER)
    ik = arm.inverse(pose.p_base_tip, pose.R_base_tip, q_seed=CORNER)
    assert ik.reachable, ik.reason


# --------------------------------------------------------------------------- (b) eq. (1)-(2) FK
def test_reference_rotations_are_right_handed():
    """The test's own Rx, Ry, Rz turn the next axis into the one after (x->y, y->z, z->x)."""
    e = np.eye(3)
    np.testing.assert_allclose(Rz(math.pi / 2) @ e[0], e[1], atol=1e-15)
    np.testing.assert_allclose(Rx(math.pi / 2) @ e[1], e[2], atol=1e-15)
    np.testing.assert_allclose(Ry(math.pi / 2) @ e[2], e[0], atol=1e-15)


@given(q=joints_within_limits)
def test_forward_matches_eq_1_and_2(q):
    """forward() equals eq. (1) P_t = R0(R1[0 L1 0]' + R2([0 L2 -l2]' + R3 R4 [0 Lt 0]')) and eq. (2)
    R_t = R0 R2 R3 R4 R5, written here with explicit cos/sin matrices; the elbow and wrist points too."""
    tip, R, wrist, elbow = reference_fk(q)
    pose = arm.forward(q)
    np.testing.assert_allclose(pose.p_base_tip, tip, atol=1e-12)
    np.testing.assert_allclose(pose.R_base_tip, R, atol=1e-12)
    np.testing.assert_allclose(pose.p_base_wrist, wrist, atol=1e-12)
    np.testing.assert_allclose(pose.p_base_elbow, elbow, atol=1e-12)


@given(q=joints_within_limits, q1=joint(1))
def test_q1_does_not_change_the_tip_orientation(q, q1):
    """The timing pulley keeps q2 absolute: changing q1 alone leaves R_base_tip unchanged."""
    q_other = q.copy()
    q_other[1] = q1
    np.testing.assert_allclose(arm.forward(q).R_base_tip, arm.forward(q_other).R_base_tip, atol=1e-12)


def test_forward_rejects_wrong_shape():
    """forward() needs exactly six joint angles."""
    with pytest.raises(ValueError, match="6 angles"):
        arm.forward([0.0] * 5)


def test_shaft_axis_is_tip_y_axis():
    """shaft_axis is the tip frame's +y axis: at zero joints (all rotations identity) it is base +y."""
    pose = arm.forward(np.zeros(6))
    np.testing.assert_allclose(arm.shaft_axis(pose.R_base_tip), [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(pose.p_base_tip, [0.0, GEO.L1_m + GEO.L2_m + GEO.Lt_m, -GEO.l2_m], atol=1e-15)


# ------------------------------------------------------------------------------ (c) unreachable
def test_target_out_of_reach_is_reported():
    """A tip 2 m away cannot be reached: reachable False, a reason about the reach, residual > 0."""
    ik = arm.inverse(np.array([0.0, 2.0, 0.0]), np.eye(3))
    assert not ik.reachable
    assert "reach" in ik.reason
    assert ik.residual_m > 0.1  # the wrist can get no closer than 1.6 m - (L1 + L2) away


@pytest.mark.parametrize(
    ("index", "value_deg"),
    [(0, 100.0), (4, 100.0), (4, -100.0), (3, 170.0)],
)
def test_target_needing_a_joint_beyond_its_limit_names_the_joint(index, value_deg):
    """A pose made by a joint beyond its limit (no other IK branch within limits) gives reachable
    False and a reason naming that joint."""
    q = np.array([0.0, -1.0, 0.5, 0.2, 0.5, 0.0])
    q[index] = math.radians(value_deg)
    pose = arm.forward(q)
    ik = arm.inverse(pose.p_base_tip, pose.R_base_tip, q_seed=q)
    assert not ik.reachable
    # q3 = 170 deg: the other wrist branch (q3 - 180, -q4, q5 + 180) breaks the q5 limit instead
    names = {f"q{index}", "q5"} if index == 3 else {f"q{index}"}
    assert any(n in ik.reason for n in names), ik.reason
    assert "outside" in ik.reason


def test_wrist_point_needing_q1_beyond_its_limit_is_reported():
    """A wrist point 70 deg above J1 needs q1 > 20 deg on both elbow branches: the IK returns the
    nearest point within the J1/J2 limits, reachable False and the reason says so."""
    rho, elev = 0.5, math.radians(70.0)
    p_wrist = np.array([0.0, rho * math.cos(elev), rho * math.sin(elev)])
    p_tip = p_wrist + np.array([0.0, GEO.Lt_m, 0.0])
    ik = arm.inverse(p_tip, np.eye(3))
    assert not ik.reachable
    assert ik.residual_m > 1e-3
    assert "reach" in ik.reason and "J1/J2 limits" in ik.reason
    assert Q_MIN[1] - 1e-12 <= ik.joints_rad[1] <= Q_MAX[1] + 1e-12


def test_inverse_rejects_non_finite_input():
    """inverse() refuses nan rather than returning garbage."""
    with pytest.raises(ValueError, match="finite"):
        arm.inverse(np.array([0.0, np.nan, 0.0]), np.eye(3))


# ---------------------------------------------------------------- (d) slider-crank drive, eq. (11)
DRIVES = [
    ("J1", NOMINAL.arm.drives.J1, 1),
    ("J2", NOMINAL.arm.drives.J2, 2),
    ("J4", NOMINAL.arm.drives.J4, 4),
]


@pytest.mark.parametrize(("name", "drive", "index"), DRIVES, ids=[d[0] for d in DRIVES])
def test_drive_jacobian_is_derivative_of_cylinder_length(name, drive, index):
    """J_a = dd/dq (so tau = J_a f by virtual work, f dd = tau dq) across the joint's whole range:
    drive_jacobian equals the central difference of cylinder_length."""
    for q in np.linspace(Q_MIN[index], Q_MAX[index], 41):
        fd = central_difference(lambda x: arm.cylinder_length(x, drive), float(q))
        assert arm.drive_jacobian(float(q), drive) == pytest.approx(fd, rel=1e-7, abs=1e-10)


@pytest.mark.parametrize(("name", "drive", "index"), DRIVES, ids=[d[0] for d in DRIVES])
def test_cylinder_length_is_law_of_cosines(name, drive, index):
    """d(q) is the distance between the crank pin (radius r, angle q + offset) and the pivot at a."""
    for q in np.linspace(Q_MIN[index], Q_MAX[index], 11):
        phi = q + drive.offset_rad
        pin = drive.r_m * np.array([math.cos(phi), math.sin(phi)])
        pivot = np.array([drive.a_m, 0.0])
        assert arm.cylinder_length(float(q), drive) == pytest.approx(np.linalg.norm(pin - pivot))


# -------------------------------------------------------------------- (e) gravity torque eq. (12)
def arm_potential(q) -> float:
    """V = M1 g z_cog1 + M2 g z_cog2, cog1 = R0 R1 [0 Lg1 0]', cog2 = R0 (R1 [0 L1 0]' +
    R2 [0 Lg2 -lg2]') (q2 absolute)."""
    m = NOMINAL.arm.masses
    R0, R1, R2 = Rz(q[0]), Rx(q[1]), Rx(q[2])
    cog1 = R0 @ R1 @ np.array([0.0, m.Lg1_m, 0.0])
    cog2 = R0 @ (R1 @ np.array([0.0, GEO.L1_m, 0.0]) + R2 @ np.array([0.0, m.Lg2_m, -m.lg2_m]))
    return m.g_m_per_s2 * (m.M1_kg * cog1[2] + m.M2_kg * cog2[2])


def potential_gradient(V, q, indices) -> np.ndarray:
    out = []
    for i in indices:

        def along(x, i=i):
            qq = np.array(q, dtype=float)
            qq[i] = x
            return V(qq)

        out.append(central_difference(along, float(q[i])))
    return np.array(out)


@given(q=joints_within_limits)
def test_gravity_torque_is_gradient_of_potential(q):
    """Holding torques [tau_g1, tau_g2] = dV/d(q1, q2) of the arm's potential energy."""
    expected = potential_gradient(arm_potential, q, (1, 2))
    np.testing.assert_allclose(arm.gravity_torque(q), expected, rtol=1e-6, atol=1e-8)


# ---------------------------------------------------------------- (f) instrument torque eq. (19)
def instrument_potential(q) -> float:
    """V_e = m g z of the instrument CoG at wrist + R0 R2 R3 R4 [0 Ltg 0]'."""
    inst, g = NOMINAL.arm.instrument, NOMINAL.arm.masses.g_m_per_s2
    _, _, wrist, _ = reference_fk(q)
    cog = wrist + Rz(q[0]) @ Rx(q[2]) @ Ry(q[3]) @ Rx(q[4]) @ np.array([0.0, inst.Ltg_m, 0.0])
    return inst.m_kg * g * cog[2]


@given(q=joints_within_limits)
def test_instrument_torque_is_gradient_of_potential(q):
    """Holding torques tau_1..tau_4 of the instrument = dV_e/d(q1..q4)."""
    expected = potential_gradient(instrument_potential, q, (1, 2, 3, 4))
    np.testing.assert_allclose(arm.instrument_torque(q), expected, rtol=1e-6, atol=1e-8)


@given(q=joints_within_limits)
def test_potentials_do_not_depend_on_yaw_or_roll(q):
    """Gravity is along z: rotating about the vertical J0 or rolling the instrument (q5) changes no
    potential, which is why the feedforward has no q0 or q5 term."""
    assert np.all(np.abs(potential_gradient(arm_potential, q, (0, 5))) < 1e-8)
    assert np.all(np.abs(potential_gradient(instrument_potential, q, (0, 5))) < 1e-8)


# --------------------------------------------------------------------- (g) yaw inertia Table 2
def table2_inertia(q1: float, q2: float) -> float:
    """I = I0z + I1y S1^2 + I1z C1^2 - 2 I1yz S1 C1 + I2y S2^2 + I2z C2^2 - 2 I2yz S2 C2."""
    y = NOMINAL.arm.yaw_inertia
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    return (
        y.I0z_kg_m2
        + y.I1y_kg_m2 * s1**2
        + y.I1z_kg_m2 * c1**2
        - 2 * y.I1yz_kg_m2 * s1 * c1
        + y.I2y_kg_m2 * s2**2
        + y.I2z_kg_m2 * c2**2
        - 2 * y.I2yz_kg_m2 * s2 * c2
    )


@given(q1=joint(1), q2=joint(2))
def test_yaw_inertia_is_table_2_formula(q1, q2):
    """yaw_inertia equals eq. (26) in the Table 2 form, and the regressor times the parameter
    vector gives the same value."""
    expected = table2_inertia(q1, q2)
    assert arm.yaw_inertia(q1, q2) == pytest.approx(expected, rel=1e-12)
    reg = arm.yaw_inertia_regressor(q1, q2) @ arm.yaw_inertia_vector()
    assert reg == pytest.approx(arm.yaw_inertia(q1, q2), rel=1e-12)


def test_yaw_inertia_positive_over_the_whole_range():
    """The inertia is positive over the whole q1 x q2 range (a dense grid, boundaries included)."""
    q1s = np.linspace(Q_MIN[1], Q_MAX[1], 61)
    q2s = np.linspace(Q_MIN[2], Q_MAX[2], 61)
    values = [arm.yaw_inertia(float(a), float(b)) for a in q1s for b in q2s]
    assert min(values) > 0.0


# --------------------------------------------------------------------- (h) gravity feedforward
@given(q=joints_within_limits, with_instrument=st.booleans())
def test_gravity_feedforward_shape_and_zero_terms(q, with_instrument):
    """Six holding torques; zero for the yaw q0 and the roll q5; J1, J2 are gravity minus springs,
    plus the instrument's torques on J1..J4 when mounted."""
    ff = arm.gravity_feedforward(q, with_instrument=with_instrument)
    assert ff.shape == (6,)
    assert ff[0] == 0.0
    assert ff[5] == 0.0
    expected = np.zeros(6)
    expected[1:3] = arm.gravity_torque(q) - arm.compensation_torque(q)
    if with_instrument:
        expected[1:5] += arm.instrument_torque(q)
    np.testing.assert_allclose(ff, expected, rtol=1e-12, atol=1e-12)
    assert np.all(np.isfinite(ff))


def test_compensation_torque_eq_13():
    """tau_gc1 = a b C1 f_gs / sqrt(a^2 + b^2 + 2 a b S1), tau_gc2 = k_s J_a2 (d2 - d_n)."""
    gc = NOMINAL.arm.gravity_compensation
    J2 = NOMINAL.arm.drives.J2
    for q1, q2 in [(-1.2, -0.5), (0.0, 0.0), (0.3, 1.0)]:
        q = np.array([0.0, q1, q2, 0.0, 0.0, 0.0])
        a, b = gc.a_m, gc.b_m
        tau1 = a * b * math.cos(q1) * gc.f_gs_n / math.sqrt(a * a + b * b + 2 * a * b * math.sin(q1))
        phi = q2 + J2.offset_rad
        d2 = math.sqrt(J2.r_m**2 + J2.a_m**2 - 2 * J2.r_m * J2.a_m * math.cos(phi))
        Ja2 = J2.r_m * J2.a_m * math.sin(phi) / d2
        tau2 = gc.k_s_n_per_m * Ja2 * (d2 - gc.d_n_m)
        np.testing.assert_allclose(arm.compensation_torque(q), [tau1, tau2], rtol=1e-12)
