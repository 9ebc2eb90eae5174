"""Tests of pneuma.robot.model.forceps: the 3-DOF wrist forceps of seed 000 (eq. (1)-(4), (6)-(9))."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _reference import Ry, Rz
from hypothesis import assume, given
from hypothesis import strategies as st
from pneuma.robot.errors import SingularConfigurationError
from pneuma.robot.model import forceps
from pneuma.robot.model.params import NOMINAL

FP = NOMINAL.forceps
finite = {"allow_nan": False, "allow_infinity": False}


def vec3(lo: float, hi: float) -> st.SearchStrategy[np.ndarray]:
    return st.tuples(*(st.floats(lo, hi, **finite) for _ in range(3))).map(np.array)


def motion_angle(i: int) -> st.SearchStrategy[float]:
    return st.floats(FP.q_min_rad[i], FP.q_max_rad[i], **finite)


motion_angles = st.tuples(motion_angle(0), motion_angle(1), motion_angle(2)).map(np.array)
"""q = (q1, q2, q3) within the forceps' limits."""

# the special values where levers vanish, mixed with arbitrary angles within the limits
special = st.sampled_from([0.0, -0.0, math.pi / 2, -math.pi / 2, 1e-300, -1e-12])
bend_with_zeros = st.one_of(special, motion_angle(0))
angles_with_zeros = st.tuples(bend_with_zeros, bend_with_zeros, motion_angle(2)).map(np.array)


# ------------------------------------------------------------------------------- eq. (1), (2)
def test_j_link_is_eq_1():
    """q1 = phi1, q2 = (phi_gL + phi_gR)/2 (the fingers' mean), q3 = phi_gL - phi_gR (the opening)."""
    phi = np.array([0.3, 0.5, 0.1])
    np.testing.assert_allclose(forceps.q_from_phi(phi), [0.3, 0.3, 0.4], atol=1e-15)
    np.testing.assert_allclose(forceps.J_LINK_INV_T @ forceps.J_LINK.T, np.eye(3), atol=1e-15)


@given(q=vec3(-2.0, 2.0))
def test_q_phi_round_trip(q):
    """q -> phi -> q is the identity (J_link is invertible)."""
    np.testing.assert_allclose(forceps.q_from_phi(forceps.phi_from_q(q)), q, atol=1e-12)


@given(x=vec3(-0.01, 0.01))
def test_x_phi_q_round_trip(x):
    """x -> phi -> x is the identity, phi = x / r for each pulley (eq. (2)), and x -> phi -> q -> phi
    -> x returns x."""
    phi = forceps.phi_from_x(x)
    np.testing.assert_allclose(phi, x / np.array([FP.r1_m, FP.rgL_m, FP.rgR_m]), rtol=1e-12)
    np.testing.assert_allclose(forceps.x_from_phi(phi), x, atol=1e-15)
    q = forceps.q_from_phi(phi)
    np.testing.assert_allclose(forceps.x_from_phi(forceps.phi_from_q(q)), x, atol=1e-15)


# ---------------------------------------------------------------------- eq. (3), (6): power
@given(f=vec3(-100.0, 100.0), x_dot=vec3(-0.1, 0.1))
def test_eq_3_conserves_power(f, x_dot):
    """Virtual work of eq. (3): with tau_phi = (J_x^T)^-1 f and phi' = J_x x', f . x' = tau_phi . phi';
    and cylinder_force_from_tau_phi inverts it."""
    tau_phi = forceps.tau_phi_from_cylinder_force(f)
    phi_dot = forceps.phi_from_x(x_dot)
    assert float(f @ x_dot) == pytest.approx(float(tau_phi @ phi_dot), rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(forceps.cylinder_force_from_tau_phi(tau_phi), f, rtol=1e-12, atol=1e-12)


@given(tau_phi=vec3(-1.0, 1.0), phi_dot=vec3(-10.0, 10.0))
def test_eq_6_conserves_power(tau_phi, phi_dot):
    """Virtual work of eq. (6): with tau_q = (J_link^T)^-1 tau_phi and q' = J_link phi',
    tau_phi . phi' = tau_q . q'."""
    tau_q = forceps.tau_q_from_tau_phi(tau_phi)
    q_dot = forceps.q_from_phi(phi_dot)
    assert float(tau_phi @ phi_dot) == pytest.approx(float(tau_q @ q_dot), rel=1e-9, abs=1e-12)


# ----------------------------------------------------------------------------- eq. (8): tip
@given(q=motion_angles)
def test_tip_position_is_the_two_link_chain(q):
    """tip = Ry(-q1) ([l1 0 0]' + Rz(q2) [l2 0 0]'): q1 bends towards +z_f, q2 towards +y_f."""
    expected = Ry(-q[0]) @ (np.array([FP.l1_m, 0.0, 0.0]) + Rz(q[1]) @ np.array([FP.l2_m, 0.0, 0.0]))
    np.testing.assert_allclose(forceps.tip_position(q), expected, atol=1e-15)


@given(q=motion_angles)
def test_tip_jacobian_is_finite_difference_of_tip_position(q):
    """J_a = d tip / d(q1, q2), column by column by central differences."""
    h = 1e-6
    J = forceps.tip_jacobian(q)
    assert J.shape == (3, 2)
    for j in range(2):
        dq = np.zeros(3)
        dq[j] = h
        fd = (forceps.tip_position(q + dq) - forceps.tip_position(q - dq)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, atol=1e-9)


@given(q=motion_angles, k=st.integers(0, 2), F=st.floats(-10.0, 10.0, **finite))
def test_tip_force_recovers_a_single_axis_force(q, k, F):
    """With the torques a force F e_k produces, tau = J_a^T F e_k, the estimate of component k is F,
    wherever that component's lever |a_k| is above the singular tolerance."""
    J = forceps.tip_jacobian(q)
    assume(np.linalg.norm(J[k]) > 1.1 * FP.singular_tolerance_m)
    e_k = np.zeros(3)
    e_k[k] = 1.0
    tau = J.T @ (F * e_k)
    est = forceps.tip_force(q, np.array([tau[0], tau[1], 0.0]))
    assert est.valid[k]
    assert est.force_n[k] == pytest.approx(F, rel=1e-12, abs=1e-12)


def test_tip_force_printed_terms_of_eq_8():
    """At q2 = 0: fy = tau_q2 / (l2 cos q2) and fz = tau_q1 / ((l1 + l2) cos q1)."""
    q = np.array([0.4, 0.0, 0.0])
    tau = np.array([0.02, 0.01, 0.0])
    f = forceps.tip_force(q, tau)
    assert f.force_n[1] == pytest.approx(tau[1] / FP.l2_m, rel=1e-12)
    assert f.force_n[2] == pytest.approx(tau[0] / ((FP.l1_m + FP.l2_m) * math.cos(0.4)), rel=1e-12)


@given(tau=st.floats(-1.0, 1.0, **finite))
def test_grasp_force_is_eq_9(tau):
    """f_ext_g = tau_q3_ext / l2."""
    assert forceps.grasp_force(tau) == pytest.approx(tau / FP.l2_m, rel=1e-15, abs=1e-300)


def test_straight_forceps_gives_no_force_along_the_shaft():
    """At q1 = q2 = 0 a force along the shaft makes no torque: fx is invalid, exactly 0.0, named in
    `singular`; fy and fz stay valid. tip_force_strict raises there."""
    q = np.array([0.0, 0.0, 0.3])
    f = forceps.tip_force(q, np.array([0.01, -0.02, 0.0]))
    assert not f.valid[0]
    assert f.force_n[0] == 0.0
    assert f.valid[1] and f.valid[2]
    assert not f.fully_valid
    assert len(f.singular) == 1 and "fx" in f.singular[0]
    assert np.all(np.isfinite(f.force_n))
    with pytest.raises(SingularConfigurationError, match="fx"):
        forceps.tip_force_strict(q, np.array([0.01, -0.02, 0.0]))


@given(q=angles_with_zeros, tau=vec3(-1.0, 1.0))
def test_tip_force_is_always_finite(q, tau):
    """Whatever q (exact zeros and right angles included), every component is finite; an invalid one
    is exactly 0.0 and is the one named in `singular` with its vanishing lever."""
    f = forceps.tip_force(q, tau)
    assert np.all(np.isfinite(f.force_n))
    J = forceps.tip_jacobian(q)
    levers = np.linalg.norm(J, axis=1)
    np.testing.assert_array_equal(f.valid, levers >= FP.singular_tolerance_m)
    assert len(f.singular) == int(np.sum(~f.valid))
    for k in np.flatnonzero(~f.valid):
        assert f.force_n[k] == 0.0
        assert any(m.startswith(("fx", "fy", "fz")[k]) for m in f.singular)
    if f.fully_valid:
        np.testing.assert_array_equal(forceps.tip_force_strict(q, tau), f.force_n)
    else:
        with pytest.raises(SingularConfigurationError):
            forceps.tip_force_strict(q, tau)


# ---------------------------------------------------------------------- eq. (4): friction
velocities = vec3(-5.0, 5.0)


@given(v=velocities, q1=motion_angle(0))
def test_friction_opposes_motion(v, q1):
    """Z has the sign of the velocity (viscous plus Coulomb both resist motion); zero velocity gives
    zero torque."""
    Z = forceps.friction_torque(v, q1)
    for zi, vi in zip(Z, v, strict=True):
        if vi != 0.0:
            assert math.copysign(1.0, zi) == math.copysign(1.0, vi)
        else:
            assert zi == 0.0


@given(v=velocities, q1=motion_angle(0))
def test_friction_capstan_factor_on_fingers_only(v, q1):
    """Coulomb part: D1 sgn(phi1') on the first joint; D_g sgn(phi_g') exp(2 mu |q1|) on both fingers;
    viscous part C phi'."""
    Z = forceps.friction_torque(v, q1)
    capstan = math.exp(2.0 * FP.mu_1 * abs(q1))
    expected = np.array(
        [
            FP.C1_nm_s_per_rad * v[0] + FP.D1_nm * np.sign(v[0]),
            FP.Cg_nm_s_per_rad * v[1] + FP.Dg_nm * np.sign(v[1]) * capstan,
            FP.Cg_nm_s_per_rad * v[2] + FP.Dg_nm * np.sign(v[2]) * capstan,
        ]
    )
    np.testing.assert_allclose(Z, expected, rtol=1e-12, atol=1e-15)
    # the first joint's friction does not depend on q1
    assert Z[0] == forceps.friction_torque(v, 0.0)[0]


@given(v=velocities, q1=motion_angle(0), deadband=st.floats(0.0, 1.0, **finite))
def test_friction_never_adds_energy(v, q1, deadband):
    """Z . phi' >= 0: friction only dissipates, with or without a velocity dead band; inside the
    dead band only the viscous term remains."""
    Z = forceps.friction_torque(v, q1, velocity_deadband_rad_s=deadband)
    assert float(Z @ v) >= 0.0
    inside = np.abs(v) <= deadband
    C = np.array([FP.C1_nm_s_per_rad, FP.Cg_nm_s_per_rad, FP.Cg_nm_s_per_rad])
    np.testing.assert_allclose(Z[inside], (C * v)[inside], rtol=1e-12, atol=0.0)
