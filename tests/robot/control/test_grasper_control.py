"""Grasping master-slave control (seed 001 sections 4-6): the slave's grasp torque estimate of
eq. (21), the master's display of beta tau_ext through eq. (2) (eq. (22)), and the valve range."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.control.actuation import grasper_closing_force
from pneuma.robot.control.grasper import MasterController, SlaveController
from pneuma.robot.model.params import NOMINAL

finite = {"allow_nan": False, "allow_infinity": False}
SLAVE = NOMINAL.grasper.slave
MASTER = NOMINAL.grasper.master
C_VISC = NOMINAL.dynamics.grasper.slave_viscosity_n_s_per_m
DT = 1e-3
pressure = st.floats(0.0, 600e3, **finite)


def pressures(slave_ab: tuple[float, float] = (0.0, 0.0), bellows: float = 0.0) -> np.ndarray:
    """An (11, 2) gauge pressure array with the slave cylinder's [cap, rod] and the bellows set."""
    p = np.zeros((11, 2))
    p[9] = slave_ab
    p[10, 0] = bellows
    return p


def J_s(x_s: float) -> float:
    """Seed 001 eq. (4): sqrt(r^2 - x_s^2)."""
    return math.sqrt(SLAVE.r_m**2 - x_s**2)


def J_m(x_m: float) -> float:
    """Seed 001 eq. (2): (1 + (x_o + x_m)^2 / L^2) L."""
    return (1.0 + (MASTER.x_o_m + x_m) ** 2 / MASTER.L_m**2) * MASTER.L_m


def test_closing_force_is_the_rod_end_minus_the_cap_end() -> None:
    """The slave's closing force (rod pulled) is A_rod p_b - A_cap p_a, from the cylinder's bore and
    rod diameters."""
    cyl = NOMINAL.pneumatics.grasper.slave
    a_cap = math.pi * cyl.bore_m**2 / 4
    a_rod = a_cap - math.pi * cyl.rod_m**2 / 4
    assert grasper_closing_force(pressures((100e3, 300e3))) == pytest.approx(a_rod * 300e3 - a_cap * 100e3)


@given(
    x0=st.floats(-1.5e-3, 1.5e-3, **finite),
    v0=st.floats(-2e-3, 2e-3, **finite),
    p_hist=st.tuples(pressure, pressure),
    p_now=st.tuples(pressure, pressure),
)
def test_slave_estimate_is_eq21_of_its_inputs(
    x0: float, v0: float, p_hist: tuple[float, float], p_now: tuple[float, float]
) -> None:
    """The piston moves at a constant speed v0 for 0.3 s (the filtered velocity has converged to
    v0); at the last tick, tau_ext = J_s(x_s) (f - c v0) with f the closing force of that tick's
    pressures (eq. (21)), and the uncompensated estimate is J_s(x_s) f."""
    slave = SlaveController(NOMINAL, DT)
    n = 300
    for k in range(n):
        slave.step(x0 + v0 * k * DT, pressures(p_hist), 0.0)
    x_last = x0 + v0 * n * DT
    p = pressures(p_now)
    slave.step(x_last, p, 0.0)
    f = grasper_closing_force(p)
    assert slave.force_n == pytest.approx(f)
    assert slave.tau_ext_nm == pytest.approx(J_s(x_last) * (f - C_VISC * v0), rel=1e-6, abs=1e-9)
    assert slave.tau_ext_uncompensated_nm == pytest.approx(J_s(x_last) * f, rel=1e-9, abs=1e-12)


@given(x=st.floats(-2.0e-3, 2.0e-3, **finite), p_now=st.tuples(pressure, pressure))
def test_without_viscosity_compensation_the_estimate_is_eq4(x: float, p_now: tuple[float, float]) -> None:
    """With the compensation off (the uncompensated curve of Fig. 10-11) tau_ext = J_s f, whatever
    the motion."""
    slave = SlaveController(NOMINAL, DT, viscosity_compensation=False)
    for k in range(20):
        slave.step(x - 1e-5 * (20 - k), pressures((2e5, 2e5)), 0.0)
    p = pressures(p_now)
    slave.step(x, p, 0.0)
    assert slave.tau_ext_nm == pytest.approx(J_s(x) * grasper_closing_force(p), rel=1e-9, abs=1e-12)


def test_slave_estimate_at_rest_reads_the_static_torque() -> None:
    """Holding still, eq. (21) reduces to J_s f: the viscosity term vanishes."""
    slave = SlaveController(NOMINAL, DT)
    p = pressures((150e3, 320e3))
    for _ in range(50):
        slave.step(0.9e-3, p, 0.9e-3)
    assert slave.tau_ext_nm == pytest.approx(J_s(0.9e-3) * grasper_closing_force(p), rel=1e-9)


def test_slave_estimate_beyond_the_crank_radius_does_not_raise() -> None:
    """An encoder reading past |x_s| = r (noise at the end of travel) is clamped for J_s: the
    estimate is finite and is 0 there (the crank is straight)."""
    slave = SlaveController(NOMINAL, DT)
    slave.step(SLAVE.r_m * 1.05, pressures((1e5, 3e5)), 0.0)
    assert slave.tau_ext_nm == pytest.approx(0.0, abs=1e-12)


def test_slave_closes_through_the_rod_end_chamber() -> None:
    """A reference past the piston (closing) drives the valve below its 5 V centre, the rod-end
    chamber's side (closing force comes from chamber b); opening drives it above."""
    close = SlaveController(NOMINAL, DT)
    opening = SlaveController(NOMINAL, DT)
    for _ in range(20):
        u_close = close.step(0.5e-3, pressures((2e5, 2e5)), 1.0e-3)
        u_open = opening.step(0.5e-3, pressures((2e5, 2e5)), 0.0)
    assert u_close < 5.0 < u_open


@given(
    x_m=st.floats(0.0, MASTER.x_m_max_m, **finite),
    tau=st.floats(-0.2, 0.5, **finite),
    beta=st.floats(0.0, 34.5, **finite),
    p_b=st.floats(0.0, 150e3, **finite),
)
def test_master_displays_beta_tau_through_eq2(x_m: float, tau: float, beta: float, p_b: float) -> None:
    """F_ref = beta tau_ext / J_m(x_m) (eq. (22) through eq. (2)), clipped at the force the bellows'
    0.1 MPa gives and at 0 for a negative (pushing) torque; tau_m_ref = beta max(tau, 0)."""
    master = MasterController(NOMINAL, DT)
    master.beta = beta
    master.step(x_m, pressures(bellows=p_b), tau)
    area = math.pi * MASTER.bellows_diameter_m**2 / 4
    F_max = MASTER.bellows_max_pressure_pa * area
    expected = min(max(beta * tau / J_m(x_m), 0.0), F_max)
    assert master.F_ref_n == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert master.tau_m_ref_nm == pytest.approx(beta * max(tau, 0.0), rel=1e-12, abs=1e-15)
    # the bellows at the pressure that makes F_ref displays beta tau on the handle (when not clipped)
    shown = master.displayed_torque_nm(x_m, pressures(bellows=master.F_ref_n / area))
    assert shown == pytest.approx(J_m(x_m) * master.F_ref_n, rel=1e-9, abs=1e-15)
    if 0.0 < beta * tau / J_m(x_m) < F_max:
        assert shown == pytest.approx(beta * tau, rel=1e-9)


def test_master_force_limit_is_17_7_newtons() -> None:
    """0.1 MPa on the 15 mm bellows: about 17.7 N, whatever torque is asked for."""
    master = MasterController(NOMINAL, DT)
    master.step(0.0, pressures(), 10.0)
    assert master.F_ref_n == pytest.approx(100e3 * math.pi * 0.015**2 / 4, rel=1e-12)
    assert master.F_ref_n == pytest.approx(17.67, abs=0.01)


def test_master_pressurises_the_bellows_to_display_a_grasp() -> None:
    """A positive grasp torque with the bellows empty drives the valve above 5 V (filling it); no
    torque with the bellows pressurised drives it below (venting)."""
    fill, vent = MasterController(NOMINAL, DT), MasterController(NOMINAL, DT)
    for _ in range(10):
        u_fill = fill.step(2e-3, pressures(bellows=0.0), 0.03)
        u_vent = vent.step(2e-3, pressures(bellows=50e3), 0.0)
    assert u_vent < 5.0 < u_fill


signed_pressure = st.floats(-101e3, 1.0e6, **finite)


@given(
    ticks=st.lists(
        st.tuples(
            st.floats(-3e-3, 3e-3, **finite),  # x_s, past the crank radius too
            st.floats(-5e-3, 5e-3, **finite),  # x_sr
            st.floats(-1e-3, 8e-3, **finite),  # x_m
            signed_pressure,
            signed_pressure,
            signed_pressure,
            st.floats(-1.0, 1.0, **finite),  # tau_ext
        ),
        min_size=1,
        max_size=60,
    ),
    beta=st.floats(0.0, 34.5, **finite),
)
def test_valve_voltages_stay_within_0_to_10_volts(ticks: list[tuple[float, ...]], beta: float) -> None:
    """Whatever the readings (noise, saturated sensors, wound-up integrators), the slave and master
    valves are commanded within [0, 10] V and finite."""
    slave, master = SlaveController(NOMINAL, DT), MasterController(NOMINAL, DT)
    master.beta = beta
    for x_s, x_sr, x_m, pa, pb, pbel, tau in ticks:
        p = pressures((pa, pb), pbel)
        u_s = slave.step(x_s, p, x_sr)
        u_m = master.step(x_m, p, tau)
        for u in (u_s, u_m):
            assert math.isfinite(u)
            assert 0.0 <= u <= 10.0
        assert math.isfinite(slave.tau_ext_nm)
