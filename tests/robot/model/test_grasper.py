"""Tests of pneuma.robot.model.grasper: the grasping master-slave of seed 001 (eq. (1)-(4), (13))."""

from __future__ import annotations

import math

import pytest
from _reference import central_difference
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.errors import ModelError
from pneuma.robot.model import grasper
from pneuma.robot.model.params import NOMINAL

MASTER = NOMINAL.grasper.master
SLAVE = NOMINAL.grasper.slave
finite = {"allow_nan": False, "allow_infinity": False}

bellows_travel = st.floats(0.0, MASTER.x_m_max_m, **finite)
"""x_m from open (0) to fully closed (5.2 mm)."""
piston_travel = st.floats(-SLAVE.r_m * 0.999, SLAVE.r_m * 0.999, **finite)
"""x_s inside the crank radius, away from the straight crank where J_s = 0."""
openings = st.floats(0.0, SLAVE.phi_max_rad, **finite)


# ------------------------------------------------------------------------------ master eq. (1)-(2)
@given(x_m=bellows_travel)
def test_eq_1_round_trip_from_displacement(x_m):
    """bellows_displacement(handle_angle(x_m)) = x_m, with tan phi_m = (x_o + x_m) / L."""
    phi = grasper.handle_angle(x_m)
    assert math.tan(phi) == pytest.approx((MASTER.x_o_m + x_m) / MASTER.L_m, rel=1e-12)
    assert grasper.bellows_displacement(phi) == pytest.approx(x_m, abs=1e-15)


@given(phi=st.floats(-0.5, 0.5, **finite))
def test_eq_1_round_trip_from_angle(phi):
    """handle_angle(bellows_displacement(phi)) = phi."""
    assert grasper.handle_angle(grasper.bellows_displacement(phi)) == pytest.approx(phi, abs=1e-12)


@given(x_m=bellows_travel)
def test_J_m_is_derivative_of_bellows_displacement(x_m):
    """J_m = dx_m / dphi_m (central difference at phi_m(x_m)): the virtual work of eq. (2),
    F_b dx_m = tau_m dphi_m, so tau_m = J_m F_b."""
    phi = grasper.handle_angle(x_m)
    fd = central_difference(grasper.bellows_displacement, phi, h=1e-6)
    assert grasper.J_m(x_m) == pytest.approx(fd, rel=1e-8)
    F_b = 10.0
    assert grasper.handle_torque(x_m, F_b) == pytest.approx(fd * F_b, rel=1e-8)
    assert grasper.bellows_force_for_torque(x_m, grasper.handle_torque(x_m, F_b)) == pytest.approx(F_b)


def test_17_n_on_the_handle_gives_the_papers_torque():
    """Seed 001 section 3: a 17 N bellows force gives tau_m of about 0.7 N m at x_m = 0 (this model's
    L and x_o give 0.64 N m: within 0.6-0.75 N m)."""
    tau = grasper.handle_torque(0.0, 17.0)
    assert 0.6 <= tau <= 0.75
    # and it is J_m(0) F_b with J_m(0) = L (1 + (x_o / L)^2)
    assert tau == pytest.approx(17.0 * MASTER.L_m * (1 + (MASTER.x_o_m / MASTER.L_m) ** 2), rel=1e-12)


def test_bellows_area_from_diameter():
    """A_b = pi d^2 / 4."""
    assert grasper.bellows_area_m2() == pytest.approx(math.pi * MASTER.bellows_diameter_m**2 / 4)


# ------------------------------------------------------------------------------- slave eq. (3)-(4)
@given(phi_s=openings)
def test_eq_3_round_trip(phi_s):
    """gripper_angle(piston_position(phi_s)) = phi_s, with x_s = r sin(phi_max - phi_s)."""
    x_s = grasper.piston_position(phi_s)
    assert x_s == pytest.approx(SLAVE.r_m * math.sin(SLAVE.phi_max_rad - phi_s), rel=1e-12, abs=1e-18)
    assert grasper.gripper_angle(x_s) == pytest.approx(phi_s, abs=1e-9)


def test_fully_open_and_closed_ends_of_eq_3():
    """phi_s = phi_max puts the piston at 0; closing (phi_s = 0) moves it r sin(phi_max)."""
    assert grasper.piston_position(SLAVE.phi_max_rad) == pytest.approx(0.0, abs=1e-18)
    assert grasper.piston_position(0.0) == pytest.approx(SLAVE.r_m * math.sin(SLAVE.phi_max_rad))


@given(x_s=piston_travel)
def test_J_s_is_derivative_of_piston_position(x_s):
    """J_s = |dx_s / dphi_s| at phi_s(x_s), by central differences (virtual work of eq. (4):
    f dx_s = tau_s dphi_s up to the sign of the closing direction)."""
    phi = grasper.gripper_angle(x_s)
    fd = central_difference(grasper.piston_position, phi, h=1e-7)
    assert grasper.J_s(x_s) == pytest.approx(abs(fd), rel=1e-6, abs=1e-12)
    assert grasper.grip_torque(x_s, 5.0) == pytest.approx(5.0 * grasper.J_s(x_s), rel=1e-15)


def test_papers_grip_force_check():
    """Seed 001 section 4: f = 51.9 N at x_s = 1.84 mm with r = 2.4 mm gives about 80 mN m (1 %)."""
    tau = grasper.grip_torque(1.84e-3, 51.9)
    assert tau == pytest.approx(SLAVE.tau_max_nm, rel=0.01)
    assert tau == pytest.approx(0.080, rel=0.01)


@pytest.mark.parametrize("x_s", [2.5e-3, -2.5e-3, 1.0])
def test_beyond_the_crank_radius_raises(x_s):
    """|x_s| > r is outside the mechanism: gripper_angle and J_s raise ModelError naming the radius."""
    with pytest.raises(ModelError, match="crank radius"):
        grasper.gripper_angle(x_s)
    with pytest.raises(ModelError, match="crank radius"):
        grasper.J_s(x_s)


def test_J_s_vanishes_at_the_straight_crank():
    """At |x_s| = r the crank is straight: J_s = 0, not an error."""
    assert grasper.J_s(SLAVE.r_m) == 0.0
    assert grasper.J_s(-SLAVE.r_m) == 0.0


# -------------------------------------------------------------------------------- eq. (13)
def test_slave_reference_scales_by_alpha():
    """alpha = 1.84 / 5.2: the fully closed master (5.2 mm) maps to the full 1.84 mm slave travel,
    and the map is linear through 0."""
    assert NOMINAL.grasper.alpha_1 == pytest.approx(1.84 / 5.2, rel=1e-15)
    assert grasper.slave_reference(MASTER.x_m_max_m) == pytest.approx(SLAVE.x_s_max_m, rel=1e-12)
    assert grasper.slave_reference(5.2e-3) == pytest.approx(1.84e-3, rel=1e-12)
    assert grasper.slave_reference(0.0) == 0.0
    assert grasper.slave_reference(2.6e-3) == pytest.approx(0.92e-3, rel=1e-12)
