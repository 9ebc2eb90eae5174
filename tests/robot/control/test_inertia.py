"""Yaw inertia estimation from step responses (seed 002 section 4.1, eq. (25)-(32)).

The expectations are derived here from the textbook second-order system, not from the module:
the unit step of omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2) and eq. (27)-(28) read backwards.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.control.arm import YawInertiaModel, variable_yaw_gains
from pneuma.robot.control.calibration import save_friction
from pneuma.robot.control.forceps import ForcepsFriction
from pneuma.robot.control.inertia import (
    StepResponse,
    fit_inertia_model,
    fit_step,
    inertia_from_response,
    load_model,
    save_model,
    second_order_step,
)
from pneuma.robot.model import arm as am
from scipy import signal

finite = {"allow_nan": False, "allow_infinity": False}


def underdamped_step(t: np.ndarray, wn: float, zeta: float, td: float) -> np.ndarray:
    """Textbook unit step of the underdamped second-order system, delayed by ``td``."""
    tau = np.clip(t - td, 0.0, None)
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    y = 1.0 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta * wn / wd * np.sin(wd * tau))
    return np.where(t >= td, y, 0.0)


# ----------------------------------------------------------------------------- second_order_step
@pytest.mark.parametrize(("wn", "zeta"), [(12.0, 0.2), (5.0, 0.5), (30.0, 0.7), (3.0, 0.05)])
def test_underdamped_step_peaks_at_the_textbook_time_and_overshoot(wn: float, zeta: float) -> None:
    """For zeta < 1 the response peaks at T_p = pi / (omega_n sqrt(1 - zeta^2)) (after the dead
    time) with the overshoot exp(-pi zeta / sqrt(1 - zeta^2)), and that peak is the maximum."""
    td = 0.012
    tp = math.pi / (wn * math.sqrt(1.0 - zeta * zeta))
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
    t = np.linspace(0.0, td + 6.0 * tp, 60001)
    y = second_order_step(t, wn, zeta, td)
    peak = second_order_step(np.array([td + tp]), wn, zeta, td)[0]
    assert peak == pytest.approx(1.0 + overshoot, rel=1e-9)
    assert y.max() == pytest.approx(1.0 + overshoot, rel=1e-6)
    assert t[int(np.argmax(y))] == pytest.approx(td + tp, abs=2 * (t[1] - t[0]))
    assert np.all(y[t < td] == 0.0), "nothing moves during the dead time"


@given(
    wn=st.floats(1.0, 60.0, **finite),
    zeta=st.floats(0.02, 0.98, **finite),
    td=st.floats(0.0, 0.05, **finite),
)
def test_underdamped_step_equals_the_closed_form(wn: float, zeta: float, td: float) -> None:
    """second_order_step equals 1 - e^(-zeta wn t) (cos wd t + zeta wn / wd sin wd t) shifted by
    the dead time."""
    t = np.linspace(0.0, 3.0, 3001)
    np.testing.assert_allclose(
        second_order_step(t, wn, zeta, td), underdamped_step(t, wn, zeta, td), atol=1e-9
    )


@pytest.mark.parametrize(("wn", "zeta"), [(8.0, 0.3), (8.0, 1.0), (8.0, 1.5), (20.0, 3.0), (4.0, 0.8)])
def test_step_matches_scipys_transfer_function_step(wn: float, zeta: float) -> None:
    """Against scipy.signal's step of omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2), under-,
    critically and overdamped alike (no dead time)."""
    t = np.linspace(0.0, 4.0, 4001)
    _, y_ref = signal.step(signal.lti([wn * wn], [1.0, 2.0 * zeta * wn, wn * wn]), T=t)
    np.testing.assert_allclose(second_order_step(t, wn, zeta, 0.0), y_ref, atol=1e-6)


def test_critically_damped_step_is_one_minus_one_plus_wn_t_exp() -> None:
    """At zeta = 1 exactly: y = 1 - (1 + omega_n t) e^(-omega_n t)."""
    wn = 10.0
    t = np.linspace(0.0, 2.0, 2001)
    np.testing.assert_allclose(
        second_order_step(t, wn, 1.0, 0.0), 1.0 - (1.0 + wn * t) * np.exp(-wn * t), atol=1e-6
    )


@given(wn=st.floats(1.0, 60.0, **finite), zeta=st.floats(1.0001, 8.0, **finite))
def test_overdamped_step_is_monotone_without_overshoot(wn: float, zeta: float) -> None:
    """For zeta > 1 the response rises monotonically from 0 towards 1 and never passes it."""
    t = np.linspace(0.0, 40.0 * zeta / wn, 4001)
    y = second_order_step(t, wn, zeta, 0.0)
    assert y[0] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(y) >= -1e-12)
    assert np.all(y <= 1.0 + 1e-12)
    assert y[-1] > 0.99


# ------------------------------------------------------------------------------------- fit_step
@given(
    wn=st.floats(3.0, 40.0, **finite),
    zeta=st.floats(0.1, 0.9, **finite),
    td=st.floats(0.0, 0.03, **finite),
    step=st.floats(0.02, 0.5, **finite),
    seed=st.integers(0, 2**16),
)
def test_fit_step_recovers_frequency_damping_and_dead_time_from_a_noisy_step(
    wn: float, zeta: float, td: float, step: float, seed: int
) -> None:
    """A 2.5 s step of height ``step`` sampled at 1 kHz with 1 % (of the step) Gaussian noise, as
    the yaw-gain experiment records it: the fit finds omega_n within 3 %, zeta within 0.03 and the
    dead time within 3 ms."""
    t = np.arange(2500) * 1e-3
    rng = np.random.default_rng(seed)
    y = step * underdamped_step(t, wn, zeta, td) + 0.01 * step * rng.standard_normal(t.size)
    r = fit_step(t, y, step)
    assert r.omega_n_rad_s == pytest.approx(wn, rel=0.03)
    assert r.zeta == pytest.approx(zeta, abs=0.03)
    assert r.dead_time_s == pytest.approx(td, abs=3e-3)
    assert r.residual_rms < 0.02, "the residual is about the noise level (1 %)"


def test_fit_step_reports_peak_and_settling_times_of_a_clean_response() -> None:
    """Noise-free: T_p is the textbook peak time (eq. (30)); the 5 % settling time is where the
    envelope e^(-zeta wn t) / sqrt(1 - zeta^2) stays below 5 % (an upper bound on T_s); an
    overdamped response reports no peak."""
    wn, zeta, td = 12.0, 0.3, 0.01
    t = np.arange(3000) * 1e-3
    r = fit_step(t, 0.1 * underdamped_step(t, wn, zeta, td), 0.1)
    assert r.peak_time_s == pytest.approx(td + math.pi / (wn * math.sqrt(1 - zeta**2)), abs=2e-3)
    envelope_ts = td - math.log(0.05 * math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert 0.5 * envelope_ts < r.settling_time_s <= envelope_ts + 1e-3
    assert r.residual_rms < 1e-6
    over = fit_step(t, 0.1 * second_order_step(t, 10.0, 2.0, 0.0), 0.1)
    assert math.isnan(over.peak_time_s)


# ---------------------------------------------------------------------------- eq. (27)-(28) back
@given(
    inertia=st.floats(1e-3, 0.5, **finite),
    wn=st.floats(3.0, 40.0, **finite),
    zeta=st.floats(0.1, 0.9, **finite),
    b_frac=st.floats(0.0, 0.9, **finite),
)
def test_inertia_from_response_inverts_the_variable_gain_law(
    inertia: float, wn: float, zeta: float, b_frac: float
) -> None:
    """The gains of eq. (27)-(28) for (I, B, omega_n, zeta) and the response they produce give
    back I and B: I = K_pp / omega_n^2, B = 2 zeta sqrt(I K_pp) - K_pd."""
    B = b_frac * 2.0 * inertia * wn * zeta  # below the full damping term, so K_pd > 0
    Kpp, Kpd = variable_yaw_gains(inertia, wn, zeta, B)
    r = StepResponse(wn, zeta, 0.0, math.nan, 0.0, 0.0)
    est_i, est_b = inertia_from_response(r, Kpp, Kpd)
    assert est_i == pytest.approx(inertia, rel=1e-12)
    assert est_b == pytest.approx(B, rel=1e-9, abs=1e-12)


@given(inertia=st.floats(1e-3, 0.5, **finite), B=st.floats(0.0, 1.0, **finite))
def test_inertia_from_response_of_fixed_gains(inertia: float, B: float) -> None:
    """Under the fixed gains of 4.1 (K_pp = 16, K_pd = 0.3) eq. (25) has omega_n = sqrt(K_pp / I)
    and zeta = (B + K_pd) / (2 sqrt(K_pp I)); from those the estimate returns (I, B)."""
    Kpp, Kpd = 16.0, 0.3
    wn = math.sqrt(Kpp / inertia)
    zeta = (B + Kpd) / (2.0 * math.sqrt(Kpp * inertia))
    est_i, est_b = inertia_from_response(StepResponse(wn, zeta, 0.0, math.nan, 0.0, 0.0), Kpp, Kpd)
    assert est_i == pytest.approx(inertia, rel=1e-12)
    assert est_b == pytest.approx(B, rel=1e-9, abs=1e-12)


# ---------------------------------------------------------------------------- fit_inertia_model
def eq26(theta: np.ndarray, q1: float, q2: float) -> float:
    """Eq. (26) in the Table 2 form, written out: I0z + I1y S1^2 + I1z C1^2 - 2 I1yz S1 C1 + ..."""
    i0, i1y, i1z, i1yz, i2y, i2z, i2yz = theta
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    return (
        i0 + i1y * s1**2 + i1z * c1**2 - 2 * i1yz * s1 * c1 + i2y * s2**2 + i2z * c2**2 - 2 * i2yz * s2 * c2
    )


@given(seed=st.integers(0, 2**16), n=st.integers(10, 30))
def test_fit_inertia_model_reproduces_noise_free_inertias_at_new_poses(seed: int, n: int) -> None:
    """Inertias generated with a known theta at n >= 10 distinct poses are fitted so that the model
    predicts I(q1, q2) exactly at other poses too. Theta itself is not identifiable (S^2 + C^2 = 1
    ties I0z, I1y, I1z and I2y, I2z), so the predictions are compared, not the parameters."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform([0.0, 0.0, 0.05, -0.03, 0.0, 0.03, -0.03], [0.02, 0.02, 0.12, 0.03, 0.05, 0.08, 0.03])
    poses = [(float(a), float(b)) for a, b in rng.uniform([-1.7, -0.2], [0.2, 1.3], size=(n, 2))]
    inertias = [eq26(theta, *q) for q in poses]
    bs = list(rng.uniform(0.1, 0.3, size=n))
    model = fit_inertia_model(poses, inertias, bs)
    assert isinstance(model, YawInertiaModel)
    assert model.B_nm_s_per_rad == pytest.approx(float(np.median(bs)))
    for q1, q2 in rng.uniform([-1.7, -0.2], [0.2, 1.3], size=(20, 2)):
        assert model.inertia(q1, q2) == pytest.approx(eq26(theta, q1, q2), rel=1e-9, abs=1e-12)


def test_fit_inertia_model_on_table2_inertias_predicts_table2() -> None:
    """Fed the Table 2 inertias at the section 4.1 sweep, the fit predicts Table 2 everywhere."""
    poses = [(math.radians(a), math.radians(65.0)) for a in range(-20, -91, -10)]
    poses += [(math.radians(-90.0), math.radians(b)) for b in range(55, -1, -10)]
    model = fit_inertia_model(poses, [am.yaw_inertia(*q) for q in poses], [0.17] * len(poses))
    for q1, q2 in [(-0.3, 0.2), (-1.2, 0.9), (0.0, 0.0), (-0.7, 1.1)]:
        assert model.inertia(q1, q2) == pytest.approx(am.yaw_inertia(q1, q2), rel=1e-9)


# ---------------------------------------------------------------------------------- persistence
def test_save_and_load_round_trip(tmp_path) -> None:
    """A saved model loads back equal, and the file says what it is."""
    m = YawInertiaModel((6.4e-3, 7.5e-3, 0.104, 0.017, 0.038, 0.073, 0.032), 0.18)
    path = tmp_path / "yaw.json"
    save_model(m, path)
    assert json.loads(path.read_text())["kind"] == "yaw_inertia"
    back = load_model(path)
    assert back == m
    assert back.inertia(-0.5, 0.4) == m.inertia(-0.5, 0.4)


def test_load_refuses_another_calibration(tmp_path) -> None:
    """A forceps friction calibration, or a JSON without a kind, is not a yaw inertia model."""
    path = tmp_path / "friction.json"
    save_friction(ForcepsFriction.table1(), path)
    with pytest.raises(ValueError, match="not a yaw inertia"):
        load_model(path)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"theta_kg_m2": [0.0] * 7, "B_nm_s_per_rad": 0.1}))
    with pytest.raises(ValueError, match="not a yaw inertia"):
        load_model(other)
