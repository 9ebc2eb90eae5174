"""The setpoint streams the experiments drive, through the supervisor in lockstep with the plant:
each reaches its controller unchanged inside its limits (the seeds' references: seed 002's yaw
steps, seed 000's sinusoids and staircases, seed 001's slave sinusoid and grasp), is clamped
outside them with a setpoint_limited event, refuses a jump beyond its bound with the reason, and is
watched by the stream watchdog. Teleoperation goes through GraspTeleop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _supervisor_rig import DT, Rig, to_state
from pneuma.robot.model import grasper as gm
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.protocol import Instrument, Mode, State

SAFETY = NOMINAL.safety
ARM_HI = np.asarray(NOMINAL.arm.limits.q_max_rad) - SAFETY.joint_limit_margin_rad


def _joint_mode() -> Rig:
    rig = Rig()
    to_state(rig, State.ENABLED)
    assert rig.sup.set_mode(Mode.JOINT).ok
    return rig


# ---------------------------------------------------------------------------------- arm joints
def test_an_arm_joint_step_reaches_the_cascades_as_a_step() -> None:
    """In joint mode a 10 deg step of q0 (seed 002 4.1-4.2) is the cascades' reference from the
    next tick on, whole (no speed or acceleration limiting), and the yaw follows it."""
    rig = _joint_mode()
    q0 = rig.sup.arm.q_cmd.copy()
    for _ in range(100):
        assert rig.sup.servo_arm_jp(q0).ok
        rig.tick()
    step = q0.copy()
    step[0] += math.radians(10.0)
    assert rig.sup.servo_arm_jp(step).ok
    rig.tick()
    np.testing.assert_array_equal(rig.sup.arm.q_ref, step)
    for _ in range(1500):
        assert rig.sup.servo_arm_jp(step).ok
        rig.tick()
    s = rig.snap()
    assert s.state == State.ENABLED and s.mode == Mode.JOINT
    assert abs(s.q[0] - step[0]) < math.radians(1.0)


def test_arm_joint_setpoints_are_clamped_into_the_limits_and_a_jump_is_refused() -> None:
    """A setpoint past a joint limit is clamped inside it by the margin, with a setpoint_limited
    event naming the joint and its range; a jump over arm_servo_jump_max_rad (20 deg) from the
    previous setpoint is refused with the reason and changes nothing; outside joint mode the
    stream is refused."""
    rig = _joint_mode()
    q = rig.sup.arm.q_cmd.copy()
    far = q.copy()
    far[4] = ARM_HI[4] + 0.05  # 3 deg past the limit
    near = q.copy()
    near[4] = ARM_HI[4] - 0.01
    for k in range(40):  # get q4 near its limit in steps under the jump bound
        step = q + (near - q) * min(1.0, (k + 1) / 30)
        assert rig.sup.servo_arm_jp(step).ok
        rig.tick()
    assert rig.sup.servo_arm_jp(far).ok
    rig.tick()
    assert rig.sup.arm.q_cmd[4] == pytest.approx(ARM_HI[4])
    notes = [d for k, d in rig.kinds_and_details() if k == "setpoint_limited"]
    assert notes and "q4" in notes[-1] and "clamped to" in notes[-1], notes
    jump = rig.sup.arm.q_cmd.copy()
    jump[0] += math.radians(25.0)
    r = rig.sup.servo_arm_jp(jump)
    assert not r.ok and "q0 would jump 25.0 deg" in r.reason and "at most 20.0 deg" in r.reason
    assert rig.sup.servo_arm_jp(np.zeros(5)).reason.startswith("an arm joint setpoint")
    assert rig.sup.set_mode(Mode.HOLD).ok
    r = rig.sup.servo_arm_jp(rig.sup.arm.q_cmd)
    assert not r.ok and "joint mode" in r.reason


def test_a_silent_arm_joint_stream_returns_to_hold() -> None:
    """The joint stream silent for servo_timeout_s: hold, last_event servo_timeout, the setpoint
    where the stream left it."""
    rig = _joint_mode()
    q = rig.sup.arm.q_cmd.copy()
    for _ in range(20):
        assert rig.sup.servo_arm_jp(q).ok
        rig.tick()
    last = rig.sup.time_s
    assert rig.until(lambda: rig.sup.mode != Mode.JOINT, 0.2)
    assert SAFETY.servo_timeout_s <= rig.t - last <= SAFETY.servo_timeout_s + 3 * DT
    s = rig.snap()
    assert s.mode == Mode.HOLD and s.last_event == "servo_timeout"
    np.testing.assert_allclose(s.q_setpoint, q)


# ------------------------------------------------------------------------------------- forceps
def test_the_forceps_sinusoids_and_staircase_pass_unchanged() -> None:
    """Seed 000 4.1: q1 and q2 60 deg sinusoids at 0.4 and 0.5 Hz streamed every tick are the
    controller's setpoint exactly, tick by tick; then a 1 deg staircase of q1 and an opening
    closing to -10 deg (4.2's grasp) too; no setpoint_limited event."""
    rig = Rig()
    to_state(rig, State.ENABLED)
    amp = math.radians(60.0)
    for k in range(2000):
        t = k * DT
        q = np.array([amp * math.sin(2 * math.pi * 0.4 * t), amp * math.sin(2 * math.pi * 0.5 * t), 0.0])
        assert rig.sup.servo_forceps_jp(q).ok
        rig.tick()
        np.testing.assert_allclose(rig.sup.forceps.q_cmd, q, atol=1e-12)
    start = rig.sup.forceps.q_cmd.copy()
    for k in range(100):
        q = start + np.array([math.radians(1.0) * (k // 10), 0.0, 0.0])
        assert rig.sup.servo_forceps_jp(q).ok
        rig.tick()
        np.testing.assert_allclose(rig.sup.forceps.q_cmd, q, atol=1e-12)
    q = rig.sup.forceps.q_cmd.copy()
    for opening in np.radians(np.linspace(0.0, -10.0, 50)):
        q[2] = opening
        assert rig.sup.servo_forceps_jp(q).ok
        rig.tick()
        np.testing.assert_allclose(rig.sup.forceps.q_cmd, q, atol=1e-12)
    assert "setpoint_limited" not in rig.kinds()


def test_forceps_setpoints_are_clamped_a_jump_refused_and_a_silent_stream_holds() -> None:
    """q3 below -10 deg is clamped (a setpoint_limited event names it); a 20 deg jump is refused
    (forceps_servo_jump_max_rad is 15 deg); the stream silent for servo_timeout_s: a servo_timeout
    event and the forceps holds its last setpoint, the robot still ENABLED in hold."""
    rig = Rig()
    to_state(rig, State.ENABLED)
    q = np.array([0.0, 0.0, math.radians(-14.0)])
    assert rig.sup.servo_forceps_jp(q).ok
    rig.tick()
    assert rig.sup.forceps.q_cmd[2] == pytest.approx(-SAFETY.forceps_squeeze_rad)
    assert any(k == "setpoint_limited" and "q3" in d for k, d in rig.kinds_and_details())
    r = rig.sup.servo_forceps_jp(np.array([math.radians(20.0), 0.0, 0.0]))
    assert not r.ok and "q1 would jump 20.0 deg" in r.reason
    held = rig.sup.forceps.q_cmd.copy()
    rig.run(SAFETY.servo_timeout_s + 5 * DT)
    assert ("servo_timeout", "forceps stream: its setpoint holds") in rig.kinds_and_details()
    s = rig.snap()
    assert s.state == State.ENABLED and s.mode == Mode.HOLD
    np.testing.assert_allclose(s.forceps_q_setpoint, held, atol=1e-12)


def test_set_forceps_moves_at_the_forceps_rate() -> None:
    """set_forceps (a goal, not a stream) is approached at forceps_rate_rad_s in the mechanical
    joints, and arrives."""
    rig = Rig()
    to_state(rig, State.ENABLED)
    goal = np.radians([20.0, 0.0, 30.0])
    assert rig.sup.set_forceps(goal).ok
    prev = rig.sup.forceps.phi_cmd.copy()
    for _ in range(1000):
        rig.tick()
        step = np.abs(rig.sup.forceps.phi_cmd - prev)
        assert np.all(step <= SAFETY.forceps_rate_rad_s * DT + 1e-12)
        prev = rig.sup.forceps.phi_cmd.copy()
    np.testing.assert_allclose(rig.sup.forceps.q_cmd, goal, atol=1e-9)
    assert not rig.sup.set_forceps(np.radians([100.0, 0.0, 0.0])).ok


# ------------------------------------------------------------------------------------- grasper
def _grasper() -> Rig:
    rig = Rig(instrument=Instrument.GRASPER)
    to_state(rig, State.ENABLED)
    return rig


def test_the_slave_sinusoid_passes_unchanged_as_piston_setpoints() -> None:
    """Seed 001 7.1's free motion: a 25 +/- 20 deg opening at 0.5 Hz, as piston setpoints x_s
    (eq. (3)) every tick, is the slave's reference exactly; the wrist forceps' stream is refused
    on the grasper."""
    rig = _grasper()
    amp, off = math.radians(20.0), math.radians(25.0)
    x = gm.piston_position(off)
    for _ in range(300):  # from where the slave holds to the sinusoid's start, within the jump bound
        x_now = rig.sup.grasp.x_sr_m
        assert rig.sup.servo_grasp_jp(x_now + float(np.clip(x - x_now, -1e-5, 1e-5))).ok
        rig.tick()
    for k in range(2000):
        x = gm.piston_position(off + amp * math.sin(2 * math.pi * 0.5 * k * DT))
        assert rig.sup.servo_grasp_jp(x).ok
        rig.tick()
        assert rig.sup.grasp.x_sr_m == pytest.approx(x, abs=1e-15)
    assert "setpoint_limited" not in rig.kinds()
    r = rig.sup.servo_forceps_jp(np.zeros(3))
    assert not r.ok and "wrist-forceps" in r.reason


def test_grasp_setpoints_are_clamped_into_the_stroke_and_a_jump_refused() -> None:
    """Past closed (x_s_max) a setpoint is clamped with a setpoint_limited event; a 1 mm jump is
    refused (grasp_servo_jump_max_m is 0.5 mm)."""
    rig = _grasper()
    x_max = NOMINAL.grasper.slave.x_s_max_m
    x = rig.sup.grasp.x_sr_m
    while x < x_max:
        x = min(x + 0.4e-3, x_max + 0.1e-3)
        assert rig.sup.servo_grasp_jp(x).ok
        rig.tick()
    assert rig.sup.grasp.x_sr_m <= x_max
    assert any(k == "setpoint_limited" and "x_s" in d for k, d in rig.kinds_and_details())
    r = rig.sup.servo_grasp_jp(rig.sup.grasp.x_sr_m - 1e-3)
    assert not r.ok and "x_s would jump 1.0 mm" in r.reason


def test_teleop_wires_master_slave_and_handle_through_grasp_teleop() -> None:
    """In teleop the operator's grip closes the master; each tick the slave's reference is
    alpha times the filtered master (seed 001 eq. (13)) and the handle's reference torque beta times
    the slave's estimated grasp torque (eq. (22)); streams for the slave are refused."""
    rig = _grasper()
    assert rig.sup.set_haptic_gain(5.0).ok
    assert rig.sup.set_mode(Mode.TELEOP).ok
    assert rig.sup.set_grip(0.8).ok
    g = rig.sup.grasp
    alpha = NOMINAL.grasper.alpha_1
    for _ in range(1500):
        rig.tick()
        assert g.x_sr_m <= alpha * g.master.x_m_filter.y + 1e-15
        assert g.master.tau_m_ref_nm == pytest.approx(5.0 * max(g.tau_ext_nm, 0.0), abs=1e-15)
    assert g.x_sr_m > 0.5 * alpha * NOMINAL.grasper.master.x_m_max_m * 0.8
    assert not rig.sup.servo_grasp_jp(g.x_sr_m).ok
