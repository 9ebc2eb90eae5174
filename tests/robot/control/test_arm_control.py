"""Arm joint control (seed 002 section 3): the variable yaw gain of eq. (27)-(28), the PD-PI
cascade's closed loop of eq. (25), and the ArmController on the plant."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pneuma.robot.control.arm import ArmController, YawInertiaModel, variable_yaw_gains
from pneuma.robot.control.inertia import fit_step
from pneuma.robot.control.pivot import PivotServo
from pneuma.robot.experiments.rig import make_plant
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL

finite = {"allow_nan": False, "allow_infinity": False}
Q_NOMINAL = np.array(NOMINAL.pivot.nominal_joints_rad)


# ------------------------------------------------------------------------- eq. (27)-(28), (25)
@given(
    inertia=st.floats(1e-4, 1.0, **finite),
    wn=st.floats(1.0, 60.0, **finite),
    zeta=st.floats(0.05, 0.95, **finite),
    b_frac=st.floats(0.0, 0.95, **finite),
)
def test_variable_yaw_gains_place_the_poles_of_eq25(
    inertia: float, wn: float, zeta: float, b_frac: float
) -> None:
    """K_pp = omega_n^2 I and K_pd = 2 sqrt(I K_pp) zeta - B (eq. (27)-(28)); then the roots of
    I s^2 + (B + K_pd) s + K_pp (eq. (25)) have modulus omega_n and damping -Re(s) / |s| = zeta."""
    B = b_frac * 2.0 * inertia * wn * zeta
    Kpp, Kpd = variable_yaw_gains(inertia, wn, zeta, B)
    assert Kpp == pytest.approx(wn**2 * inertia, rel=1e-12)
    assert Kpd == pytest.approx(2.0 * math.sqrt(inertia * Kpp) * zeta - B, rel=1e-9, abs=1e-15)
    poles = np.roots([inertia, B + Kpd, Kpp])
    assert np.all(np.abs(poles) == pytest.approx(wn, rel=1e-9))
    assert np.all(-poles.real / np.abs(poles) == pytest.approx(zeta, rel=1e-9, abs=1e-12))


@given(inertia=st.floats(1e-4, 1.0, **finite), B=st.floats(0.0, 5.0, **finite))
def test_variable_yaw_derivative_gain_is_never_negative(inertia: float, B: float) -> None:
    """Where the joint's own viscosity already exceeds the damping asked for, K_pd is 0, not a
    negative (destabilising) gain."""
    _, Kpd = variable_yaw_gains(inertia, 2 * math.pi * 2.0, 0.5, B)
    assert Kpd >= 0.0


def simulate_cascade(
    inertia: float, B: float, Kpp: float, Kpd: float, step: float, duration_s: float = 2.5
) -> tuple[np.ndarray, np.ndarray]:
    """Euler (dt 1e-4) of a PD position loop over a PI torque loop on a pure inertia with viscous
    friction. The torque source is an integrator, tau' = K_a u (a chamber charged by its valve),
    whose PI loop closes near 2000 rad/s: the "K_a large" reading of eq. (24) -> (25). Returns
    the response at 1 kHz."""
    dt = 1e-4
    Ka_Kp, Ka_Ki = 2000.0, 2.0e5  # force-loop gains times K_a: 1/s and 1/s^2
    q = qd = tau = integral = 0.0
    t_out, q_out = [], []
    for k in range(round(duration_s / dt)):
        tau_ref = Kpp * (step - q) - Kpd * qd  # the PD law, no derivative kick on the step
        e = tau_ref - tau
        integral += Ka_Ki * e * dt
        tau += (Ka_Kp * e + integral) * dt
        qd += (tau - B * qd) / inertia * dt
        q += qd * dt
        if (k + 1) % 10 == 0:
            t_out.append((k + 1) * dt)
            q_out.append(q)
    return np.array(t_out), np.array(q_out)


@pytest.mark.parametrize(
    ("inertia", "B", "gains"),
    [
        (0.02, 0.17, None),
        (0.06, 0.17, None),
        (0.15, 0.10, None),
        (0.10, 0.17, (16.0, 0.3)),  # the fixed gains of 4.1
        (0.03, 0.05, (16.0, 0.3)),
    ],
)
def test_pd_pi_cascade_closes_as_eq25(inertia: float, B: float, gains: tuple[float, float] | None) -> None:
    """With a fast torque loop the position loop answers as I s^2 + (B + K_pd) s + K_pp: the
    fitted step has omega_n = sqrt(K_pp / I) and zeta = (B + K_pd) / (2 sqrt(K_pp I)) within 5 %."""
    # None: the variable gain of 4.2 (2 Hz, zeta 0.5) for this inertia
    Kpp, Kpd = variable_yaw_gains(inertia, 2 * math.pi * 2.0, 0.5, B) if gains is None else gains
    step = math.radians(10.0)
    t, q = simulate_cascade(inertia, B, Kpp, Kpd, step)
    r = fit_step(t, q, step)
    assert r.omega_n_rad_s == pytest.approx(math.sqrt(Kpp / inertia), rel=0.05)
    assert r.zeta == pytest.approx((B + Kpd) / (2.0 * math.sqrt(Kpp * inertia)), rel=0.05)
    assert q[-1] == pytest.approx(step, rel=0.02), "no steady error: the PI removes it"


# ----------------------------------------------------------------------------------- Table 2
@given(q1=st.floats(-math.pi, math.pi, **finite), q2=st.floats(-math.pi, math.pi, **finite))
def test_table2_inertia_model_reproduces_the_arm_model(q1: float, q2: float) -> None:
    """YawInertiaModel.table2 predicts the arm model's eq. (26) inertia at any pose, with Table 2's B."""
    m = YawInertiaModel.table2()
    assert m.inertia(q1, q2) == pytest.approx(am.yaw_inertia(q1, q2), rel=1e-12)
    assert m.B_nm_s_per_rad == NOMINAL.arm.yaw_inertia.B_nm_s_per_rad


# ------------------------------------------------------------------------------- on the plant
def run_arm(
    ref_at: Callable[[float], np.ndarray],
    duration_s: float,
    start: np.ndarray | None = None,
    ctrl: ArmController | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Close the ArmController around a noisy, 10 %-mismatched plant; returns the times and the true
    joint errors (deg) against ``ref_at(t)``."""
    plant = make_plant()
    if start is not None:
        plant.reset(start)
    ctrl = ArmController(plant.nominal) if ctrl is None else ctrl
    u = np.full(11, 5.0)
    frame = plant.read()
    t_log, err = [], []
    for k in range(round(duration_s / 1e-3)):
        ref = ref_at(k * 1e-3)
        u[:6] = ctrl.step(frame.arm_encoder_rad, frame.pressure_gauge_pa, ref)
        assert np.all((u[:6] >= 0.0) & (u[:6] <= 10.0))
        frame = plant.step(u)
        t_log.append((k + 1) * 1e-3)
        err.append(np.degrees(plant.truth().arm_q_rad - ref))
    return np.array(t_log), np.array(err)


def test_arm_controller_holds_the_nominal_pose() -> None:
    """From rest at the nominal pivot pose, every joint stays within 1 deg of it after 1.5 s."""
    t, err = run_arm(lambda t: Q_NOMINAL, 2.0)
    assert np.all(np.abs(err[t >= 1.5]) < 1.0), np.abs(err[t >= 1.5]).max(axis=0)


def test_arm_controller_brings_every_joint_back_from_an_offset() -> None:
    """Started 3 deg off the nominal pose on every joint, all joints are within 1 deg of it from
    1.5 s on."""
    start = Q_NOMINAL + np.radians([3.0, -3.0, 3.0, -3.0, 3.0, -3.0])
    t, err = run_arm(lambda t: Q_NOMINAL, 2.0, start=start)
    assert np.abs(err[0]).min() > 2.5, "the joints did start off the pose"
    assert np.all(np.abs(err[t >= 1.5]) < 1.0), np.abs(err[t >= 1.5]).max(axis=0)


def test_yaw_step_with_the_variable_gain_settles_within_a_degree() -> None:
    """A 10 deg step of q0 at t = 1 s under the variable gain: 1.5 s after it q0 is within 1 deg of
    the new reference (and stays there), the other joints within 1 deg of theirs; the yaw gains
    are those of eq. (27)-(28) at the current pose."""
    step_at = 1.0

    def ref(t: float) -> np.ndarray:
        r = Q_NOMINAL.copy()
        if t >= step_at:
            r[0] += math.radians(10.0)
        return r

    ctrl = ArmController(make_plant().nominal)
    t, err = run_arm(ref, step_at + 2.0, ctrl=ctrl)
    assert np.abs(err[(t > step_at) & (t < step_at + 0.1), 0]).max() > 9.0, "the step was seen"
    late = t >= step_at + 1.5
    assert np.all(np.abs(err[late]) < 1.0), np.abs(err[late]).max(axis=0)
    Kpp, Kpd = ctrl.gains_used
    inertia = YawInertiaModel.table2().inertia(Q_NOMINAL[1], Q_NOMINAL[2])
    wn = 2 * math.pi * NOMINAL.gains.arm.yaw_omega_n_hz
    assert Kpp[0] == pytest.approx(wn**2 * inertia, rel=0.02)  # the encoder q1, q2 are near nominal
    assert Kpp[1:] == pytest.approx(NOMINAL.gains.arm.Kpp_nm_per_rad[1:])
    assert Kpd[1:] == pytest.approx(NOMINAL.gains.arm.Kpd_nm_s_per_rad[1:])


@pytest.mark.parametrize("joint", range(6))
def test_a_five_degree_step_on_each_joint_settles(joint: int) -> None:
    """A 5 deg step of one joint's reference at t = 0.5 s: from 1.5 s after it every joint is
    within 1 deg of its reference."""

    def ref(t: float) -> np.ndarray:
        r = Q_NOMINAL.copy()
        if t >= 0.5:
            r[joint] += math.radians(5.0)
        return r

    t, err = run_arm(ref, 2.5)
    late = t >= 2.0
    assert np.all(np.abs(err[late]) < 1.0), np.abs(err[late]).max(axis=0)


@pytest.mark.slow
def test_pivot_motion_keeps_the_instrument_roll() -> None:
    """The first 1.25 s of the pivot experiment's motion (psi = theta = 15 deg sin(0.4 pi t), roll
    0), where q3 and q5 turn fastest: the servo's setpoints keep within the velocity limits and the
    instrument's measured roll (eq. (34)-(35) frame) stays within 5 deg of the commanded 0, every
    joint within 5 deg of its setpoint."""
    plant = make_plant()
    ctrl = ArmController(plant.nominal)
    rcm = pv.default_rcm(plant.nominal)
    servo = PivotServo(rcm, Q_NOMINAL, plant.nominal)
    amp = math.radians(15.0)
    u = np.full(11, 5.0)
    frame = plant.read()
    rolls, joint_err = [], []
    for k in range(2250):
        s = max(k * 1e-3 - 1.0, 0.0)
        w = amp * math.sin(2 * math.pi * 0.2 * s)
        assert servo.set_target([w, w, 0.10, 0.0], at_s=k * 1e-3) == ""
        q_cmd = servo.step()
        assert servo.refused is None, servo.refused
        u[:6] = ctrl.step(frame.arm_encoder_rad, frame.pressure_gauge_pa, q_cmd)
        frame = plant.step(u)
        q = plant.truth().arm_q_rad
        pose = am.forward(q, plant.params.arm)
        rolls.append(math.degrees(pv.pivot_from_tip(rcm, pose.p_base_tip, pose.R_base_tip).roll_rad))
        joint_err.append(np.degrees(q - q_cmd))
    assert np.ptp(np.degrees(servo.q_goal - Q_NOMINAL)) > 30.0, "the wrist did turn"
    assert np.abs(rolls).max() < 5.0
    assert np.abs(joint_err).max() < 5.0, np.abs(joint_err).max(axis=0)
