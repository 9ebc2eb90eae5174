"""The robot core in process (no Zenoh): CRTK operating states, modes, the RCM, the haptic gain,
the watchdogs (servo timeout, stale or implausible sensors, lost commanders), the estop and the
pivot limits. The simulated plant advances one tick per ``core.tick``, so everything here runs in
simulated time (1 ms a tick) and repeats exactly."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest
from pneuma.robot.io import GroundTruth, SensorFrame
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.protocol import Mode, State
from pneuma.robot.runtime.core import RobotCore, Snapshot
from pneuma.robot.runtime.states import TRANSITIONS
from pneuma.sim.robot_io import SimIO

DT = 1e-3
SAFETY = NOMINAL.safety
LIMITS = NOMINAL.pivot
ATM_PA = NOMINAL.pneumatics.air.atmosphere_pa
ALL_STATES = [State.DISABLED, State.ENABLED, State.PAUSED, State.FAULT]


class TestIO:
    """The simulated IO with a test's hands on it: records every exchange's dump-valve flag, can
    freeze the sensor link (the previous frame object, same seq, comes back) and can alter frames."""

    __test__ = False  # not a pytest class
    kind = "sim"

    def __init__(self) -> None:
        self.sim = SimIO()
        self.vents: list[bool] = []
        self.stale = False
        self.alter: Callable[[SensorFrame], SensorFrame] | None = None
        self._last: SensorFrame | None = None

    def exchange(self, volts: np.ndarray, vent: bool) -> SensorFrame:
        self.vents.append(vent)
        frame = self.sim.exchange(volts, vent)
        if self.stale and self._last is not None:
            return self._last
        if self.alter is not None:
            frame = self.alter(frame)
        self._last = frame
        return frame

    def truth(self) -> GroundTruth:
        return self.sim.truth()

    def set_hand_guide_force(self, force_base_n: np.ndarray) -> None:
        self.sim.set_hand_guide_force(force_base_n)

    def set_grip(self, closure: float) -> None:
        self.sim.set_grip(closure)

    def set_trocar(self, p_base_rcm_m: np.ndarray | None) -> None:
        self.sim.set_trocar(p_base_rcm_m)

    def set_jig(self, jig: str) -> None:
        self.sim.set_jig(jig)

    def close(self) -> None:
        self.sim.close()


class Rig:
    """A core, its IO and the simulated clock; keeps every event the snapshots hand over."""

    def __init__(self, io: TestIO | None = None) -> None:
        self.io = io if io is not None else TestIO()
        self.core = RobotCore(self.io)
        self.k = 0
        self.events: list[tuple[str, str]] = []
        self.last_servo_s: float | None = None

    @property
    def t(self) -> float:
        """The time of the latest tick."""
        return (self.k - 1) * DT

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.core.tick(self.k * DT)
            self.k += 1

    def run(self, seconds: float) -> None:
        self.tick(round(seconds / DT))

    def snap(self) -> Snapshot:
        s = self.core.snapshot()
        self.events.extend(self.core.take_events())
        return s

    def kinds(self) -> list[str]:
        self.snap()
        return [k for k, _ in self.events]

    def until(self, pred: Callable[[], bool], max_s: float) -> bool:
        for _ in range(round(max_s / DT)):
            if pred():
                return True
            self.tick()
        return pred()

    def enable_still(self) -> None:
        """Enabled in hold, the tool settled so that the RCM may be registered."""
        self.tick(5)
        assert self.core.command("enable").ok
        assert self.until(lambda: self.core.register_allowed().ok, 3.0), self.core.register_allowed()

    def pivot(self) -> np.ndarray:
        """Enabled in pivot mode about an RCM at the tool tip; returns the measured pivot."""
        self.enable_still()
        assert self.core.register_rcm().ok
        r = self.core.set_mode(Mode.PIVOT)
        assert r.ok, r.reason
        p = self.snap().pivot_measured
        assert p is not None
        return p

    def stream(self, target: list[float] | np.ndarray, seconds: float, every: int = 10) -> list[Snapshot]:
        """servo_pivot(target) every ``every`` ticks for ``seconds``; a snapshot after each tick."""
        out = []
        for i in range(round(seconds / DT)):
            if i % every == 0:
                self.last_servo_s = self.core.time_s
                r = self.core.servo_pivot(np.asarray(target, dtype=float), self.last_servo_s)
                assert r.ok, r.reason
            self.tick()
            out.append(self.snap())
        return out


def to_state(rig: Rig, state: State) -> None:
    rig.tick(5)
    if state in (State.ENABLED, State.PAUSED):
        assert rig.core.command("enable").ok
    if state == State.PAUSED:
        assert rig.core.command("pause").ok
    if state == State.FAULT:
        assert rig.core.estop().ok
    rig.tick(5)
    assert rig.snap().state == state


def gauge_max(rig: Rig) -> float:
    """The highest true chamber pressure, Pa gauge (chambers that exist)."""
    p = rig.io.sim.plant.truth().pressure_pa - ATM_PA
    return float(np.max(p))


def cone(p: np.ndarray) -> float:
    return pv.cone_angle_rad(pv.PivotPose.from_array(p))


# ------------------------------------------------------------------------------ CRTK states
def test_crtk_sequence_disabled_enable_pause_resume_disable() -> None:
    """From DISABLED, pause and resume are refused with a reason naming the states they are
    allowed from; enable -> ENABLED, pause -> PAUSED, resume -> ENABLED, disable -> DISABLED."""
    rig = Rig()
    rig.tick(5)
    core = rig.core
    assert core.snapshot().state == State.DISABLED
    for verb in ("pause", "resume"):
        r = core.command(verb)
        assert not r.ok
        assert "DISABLED" in r.reason
        for allowed in TRANSITIONS[verb]:
            assert allowed.value in r.reason
        assert core.snapshot().state == State.DISABLED
    for verb, expected in (
        ("enable", State.ENABLED),
        ("pause", State.PAUSED),
        ("resume", State.ENABLED),
        ("disable", State.DISABLED),
    ):
        r = core.command(verb)
        assert r.ok, r.reason
        rig.tick(3)
        assert core.snapshot().state == expected


@pytest.mark.parametrize("start", ALL_STATES, ids=lambda s: s.value)
@pytest.mark.parametrize("verb", list(TRANSITIONS))
def test_every_transition_follows_the_table(verb: str, start: State) -> None:
    """Each of enable, disable, pause, resume from each state does what states.TRANSITIONS says:
    the listed target state, or a refusal that leaves the state alone and names the allowed ones."""
    rig = Rig()
    to_state(rig, start)
    r = rig.core.command(verb)
    table = TRANSITIONS[verb]
    if start in table:
        assert r.ok, r.reason
        assert rig.core.snapshot().state == table[start]
    else:
        assert not r.ok
        assert all(s.value in r.reason for s in table)
        assert rig.core.snapshot().state == start


# ------------------------------------------------------------------------- modes and the RCM
def test_mode_changes_need_enabled() -> None:
    """In DISABLED and in PAUSED every mode change is refused, with a reason naming ENABLED."""
    rig = Rig()
    rig.tick(5)
    for mode in Mode:
        r = rig.core.set_mode(mode)
        assert not r.ok and "ENABLED" in r.reason
    to_state(rig, State.PAUSED)
    r = rig.core.set_mode(Mode.HAND_GUIDE)
    assert not r.ok and "ENABLED" in r.reason
    assert rig.snap().mode == Mode.HOLD


def test_pivot_mode_needs_a_registered_rcm() -> None:
    """Enabled without an RCM, pivot mode is refused with a reason mentioning the RCM; the mode
    stays hold."""
    rig = Rig()
    to_state(rig, State.ENABLED)
    r = rig.core.set_mode(Mode.PIVOT)
    assert not r.ok and "RCM" in r.reason
    assert rig.snap().mode == Mode.HOLD


def test_register_rcm_needs_enabled_hold_or_hand_guide_and_a_still_tool() -> None:
    """register_rcm is refused in DISABLED, while a hand-guiding force moves the tool and in pivot
    mode; registered with the tool still, the RCM is the tool tip of the forward kinematics."""
    rig = Rig()
    core = rig.core
    rig.tick(5)
    r = core.register_rcm()
    assert not r.ok and "ENABLED" in r.reason
    assert not rig.snap().register_allowed.ok

    rig.enable_still()
    assert core.set_mode(Mode.HAND_GUIDE).ok
    core.set_hand_guide_force(np.array([0.0, 0.0, 2.0]))
    rig.run(0.05)
    r = core.register_rcm()
    assert not r.ok and "moving" in r.reason
    s = rig.snap()
    assert not s.register_allowed.ok and "moving" in s.register_allowed.reason
    assert s.rcm is None

    core.set_hand_guide_force(np.zeros(3))  # let go: the arm coasts and comes to rest
    assert rig.until(lambda: core.register_allowed().ok, 6.0), core.register_allowed()
    r = core.register_rcm()
    assert r.ok, r.reason
    s = rig.snap()
    assert s.rcm is not None and s.mode == Mode.HAND_GUIDE
    tip = am.forward(s.q, NOMINAL.arm).p_base_tip
    assert np.linalg.norm(s.rcm - tip) < 1e-3
    assert "rcm_registered" in rig.kinds()

    assert core.set_mode(Mode.HOLD).ok


def test_register_rcm_is_refused_in_pivot_mode() -> None:
    """In pivot mode (about an RCM registered before) register_rcm is refused: it needs hold or
    hand-guide, and the RCM stays where it was."""
    rig = Rig()
    rig.pivot()
    rcm = rig.snap().rcm
    r = rig.core.register_rcm()
    assert not r.ok and "hold or hand-guide" in r.reason
    s = rig.snap()
    assert not s.register_allowed.ok
    np.testing.assert_array_equal(s.rcm, rcm)


# ------------------------------------------------------------------------------ haptic gain
def test_haptic_gain_above_the_stability_limit_is_refused() -> None:
    """beta above core.beta_max is refused with the limit in the message (gain unchanged); a beta
    below it is accepted and reported by the snapshot."""
    rig = Rig()
    core = rig.core
    before = core.snapshot().haptic_gain
    r = core.set_haptic_gain(core.beta_max * 1.01)
    assert not r.ok
    assert f"{core.beta_max:.2f}" in r.reason and "stability limit" in r.reason
    assert core.snapshot().haptic_gain == before
    beta = core.beta_max * 0.5
    assert core.set_haptic_gain(beta).ok
    s = core.snapshot()
    assert s.haptic_gain == pytest.approx(beta)
    assert s.haptic_gain_max == pytest.approx(core.beta_max)


# ----------------------------------------------------------------------------------- watchdogs
def test_servo_timeout_returns_to_hold_after_50_ms() -> None:
    """Pivot mode fed every 10 ms then not at all: 50-60 ms (simulated) after the last setpoint
    the mode is hold with last_event servo_timeout (and a servo_timeout event); servo_pivot is
    then refused until pivot mode is entered again."""
    rig = Rig()
    p0 = rig.pivot()
    rig.stream(p0, 0.2)
    last = rig.last_servo_s
    assert last is not None
    assert rig.until(lambda: rig.snap().mode != Mode.PIVOT, 0.2)
    elapsed = rig.t - last
    assert 0.050 <= elapsed <= 0.060, elapsed
    s = rig.snap()
    assert s.mode == Mode.HOLD and s.state == State.ENABLED
    assert s.last_event == "servo_timeout"
    assert "servo_timeout" in rig.kinds()
    assert not rig.core.servo_pivot(p0, rig.core.time_s).ok


def test_stale_sensors_fault_and_block_enable_until_frames_flow() -> None:
    """The same frame (same seq) coming back for ~20 ms faults an ENABLED robot with
    sensor_stale; enable is refused while the link is stale and accepted once frames flow."""
    rig = Rig()
    to_state(rig, State.ENABLED)
    rig.run(0.05)
    rig.io.stale = True
    last_fresh = rig.t
    assert rig.until(lambda: rig.snap().state == State.FAULT, 0.1)
    assert 0.019 <= rig.t - last_fresh <= 0.025, rig.t - last_fresh
    s = rig.snap()
    assert any("sensor_stale" in f for f in s.faults), s.faults
    rig.run(0.02)
    r = rig.core.command("enable")
    assert not r.ok and "sensor_stale" in r.reason
    assert rig.snap().state == State.FAULT

    rig.io.stale = False
    rig.tick(3)
    r = rig.core.command("enable")
    assert r.ok, r.reason
    rig.run(0.05)
    s = rig.snap()
    assert s.state == State.ENABLED and s.faults == []


def _pressure(pa: float) -> Callable[[SensorFrame], SensorFrame]:
    def alter(f: SensorFrame) -> SensorFrame:
        p = f.pressure_gauge_pa.copy()
        p[3, 0] = pa
        return replace(f, pressure_gauge_pa=p)

    return alter


def _pot_offset(deg: float) -> Callable[[SensorFrame], SensorFrame]:
    def alter(f: SensorFrame) -> SensorFrame:
        pot = f.arm_encoder_rad.copy()
        pot[2] += math.radians(deg)
        return replace(f, arm_pot_rad=pot)

    return alter


@pytest.mark.parametrize(
    ("alter", "fault"),
    [
        (_pressure(SAFETY.pressure_max_gauge_pa + 20e3), "pressure_implausible"),
        (_pressure(SAFETY.pressure_max_gauge_pa - 20e3), None),
        (_pot_offset(4.0), "encoder_pot_disagree"),
        (_pot_offset(2.0), None),
    ],
    ids=["pressure-above-max", "pressure-below-max", "pot-4deg", "pot-2deg"],
)
def test_implausible_readings_fault(alter: Callable[[SensorFrame], SensorFrame], fault: str | None) -> None:
    """A chamber reading above pressure_max_gauge_pa, or a joint's potentiometer more than 3 deg
    from its encoder, faults an ENABLED robot at once (and enable is refused while it lasts);
    readings just inside the limits do not."""
    rig = Rig()
    to_state(rig, State.ENABLED)
    rig.io.alter = alter
    rig.run(0.05)
    s = rig.snap()
    if fault is None:
        assert s.state == State.ENABLED, s.faults
        return
    assert s.state == State.FAULT
    assert any(fault in f for f in s.faults), s.faults
    r = rig.core.command("enable")
    assert not r.ok and fault in r.reason
    rig.io.alter = None
    rig.tick(2)
    assert rig.core.command("enable").ok


def _prepare(rig: Rig, where: str) -> None:
    if where == "disabled":
        rig.run(0.05)
    elif where == "paused":
        to_state(rig, State.PAUSED)
    elif where == "pivot":
        p0 = rig.pivot()
        rig.stream(p0, 0.05)
    else:
        to_state(rig, State.ENABLED)
        assert rig.core.set_mode(Mode(where)).ok
        rig.run(0.05)


@pytest.mark.parametrize("where", ["disabled", "paused", "hold", "hand-guide", "teleop", "pivot"])
def test_estop_vents_from_any_state_and_mode(where: str) -> None:
    """estop from any state or mode: FAULT with the fault 'estop' at once, every later exchange
    with the dump valve open, the chambers at ~0 gauge within 0.5 s; enable then works."""
    rig = Rig()
    _prepare(rig, where)
    assert gauge_max(rig) > 100e3  # the chambers hold air before
    assert rig.core.estop().ok
    s = rig.snap()
    assert s.state == State.FAULT and "estop" in s.faults and s.mode == Mode.HOLD
    assert s.last_event == "estop"
    n = len(rig.io.vents)
    rig.run(0.5)
    assert all(rig.io.vents[n:])
    assert gauge_max(rig) < 5e3
    assert rig.snap().state == State.FAULT
    r = rig.core.command("enable")
    assert r.ok, r.reason
    rig.tick(2)
    s = rig.snap()
    assert s.state == State.ENABLED and s.faults == [] and s.mode == Mode.HOLD
    assert not rig.io.vents[-1]


def test_losing_every_commander_stops_streaming_and_does_not_resume() -> None:
    """Pivot streaming with commander 'a': when the set of commanders becomes empty the mode is
    hold with last_event commanders_lost; when 'a' comes back the mode stays hold, the joint
    setpoint does not move and the stream is refused until a new mode command."""
    rig = Rig()
    rig.core.set_commanders({"a"})
    p0 = rig.pivot()
    rig.stream(p0 + np.array([0.0, 0.0, 0.01, 0.0]), 0.1)
    rig.core.set_commanders(set())
    s = rig.snap()
    assert s.mode == Mode.HOLD and s.state == State.ENABLED
    assert s.last_event == "commanders_lost"
    assert "commanders_lost" in rig.kinds()
    rig.tick()
    q_sp = rig.snap().q_setpoint
    rig.core.set_commanders({"a"})
    for _ in range(20):
        rig.run(0.01)
        s = rig.snap()
        assert s.mode == Mode.HOLD
        np.testing.assert_array_equal(s.q_setpoint, q_sp)
    assert not rig.core.servo_pivot(p0, rig.core.time_s).ok
    assert rig.snap().commanders == ["a"]


# ------------------------------------------------------------------------------- pivot limits
def test_pivot_setpoints_are_limited_and_below_45_mm_only_the_depth_follows() -> None:
    """A stream asking yaw 1.0 rad (pitch 0) at 50 mm depth, from the RCM (depth 0): a
    setpoint_limited event names the yaw clamp and the depth rule; while the depth setpoint is
    under 45 mm the yaw and pitch setpoints do not move; then the yaw follows up to the top of its
    range and never beyond, the shaft within the cone."""
    rig = Rig()
    p0 = rig.pivot()
    assert abs(p0[2]) < 1e-3  # registered at the tip: no insertion yet
    target = [1.0, 0.0, 0.05, 0.0]
    snaps = rig.stream(target, 2.2)
    details = [d for k, d in rig.events if k == "setpoint_limited"]
    assert details, rig.events
    assert "yaw 1.000 rad clamped" in details[0] and "only the depth follows" in details[0]
    sp = np.array([s.pivot_setpoint for s in snaps])
    lo, hi = LIMITS.yaw_range_rad
    assert np.all((sp[:, 0] >= lo - 1e-12) & (sp[:, 0] <= hi + 1e-12))
    assert np.all(sp[:, 2] <= 0.05 + 1e-12)
    shallow = sp[:, 2] < LIMITS.depth_range_m[0]
    assert shallow.sum() > 500
    np.testing.assert_array_equal(sp[shallow, 0], p0[0])
    np.testing.assert_array_equal(sp[shallow, 1], p0[1])
    assert sp[-1, 0] == pytest.approx(hi, abs=1e-9)
    assert sp[-1, 2] == pytest.approx(0.05, abs=1e-9)
    assert sp[-1, 1] == pytest.approx(0.0, abs=1e-9)
    assert all(cone(p) <= LIMITS.cone_half_angle_rad + 1e-9 for p in sp)


def test_the_cone_limit_brings_the_setpoint_inside_the_cone() -> None:
    """yaw 1.0 and pitch -1.0 rad at 50 mm depth: clamped into the yaw and pitch ranges and then
    into the cone; the pivot setpoint the arm is sent to stays within the cone half angle."""
    rig = Rig()
    p0 = rig.pivot()
    rig.stream([p0[0], p0[1], 0.05, 0.0], 1.0)
    snaps = rig.stream([1.0, -1.0, 0.05, 0.0], 1.2)
    assert any("cone" in d for k, d in rig.events if k == "setpoint_limited")
    worst = max(cone(s.pivot_setpoint) for s in snaps)
    assert worst <= LIMITS.cone_half_angle_rad + 1e-9, math.degrees(worst)


# ------------------------------------------------------------------------------------ findings
def test_pause_stops_pivot_motion() -> None:
    """Paused while a pivot setpoint is still ramping (yaw toward 0.3 rad), the arm's setpoint
    stops: the joint and pivot setpoints do not change while PAUSED."""
    rig = Rig()
    p0 = rig.pivot()
    rig.stream([p0[0], p0[1], 0.05, 0.0], 1.0)
    rig.stream([0.3, p0[1], 0.05, 0.0], 0.05)
    assert rig.core.command("pause").ok
    rig.tick()
    s0 = rig.snap()
    rig.run(0.3)
    s1 = rig.snap()
    assert s1.state == State.PAUSED
    np.testing.assert_allclose(s1.q_setpoint, s0.q_setpoint, atol=1e-6)


def test_enable_after_disable_starts_in_hold() -> None:
    """Disabled while in pivot mode, enabled again: the robot starts in hold (the stream refused
    until pivot mode is entered again)."""
    rig = Rig()
    p0 = rig.pivot()
    rig.stream(p0, 0.05)
    assert rig.core.command("disable").ok
    rig.run(0.05)
    assert rig.core.command("enable").ok
    rig.tick()
    assert rig.snap().mode == Mode.HOLD
    assert not rig.core.servo_pivot(p0, rig.core.time_s).ok


def test_hold_after_a_hand_guided_push_settles() -> None:
    """Hand-guided with a 2 N push along z for 50 ms, then hold: within 2 s the arm rests at the
    hold setpoint (every joint within 0.05 rad of it over the following second)."""
    rig = Rig()
    core = rig.core
    rig.enable_still()
    assert core.set_mode(Mode.HAND_GUIDE).ok
    core.set_hand_guide_force(np.array([0.0, 0.0, 2.0]))
    rig.run(0.05)
    core.set_hand_guide_force(np.zeros(3))
    assert core.set_mode(Mode.HOLD).ok
    hold = rig.snap().q_setpoint
    rig.run(2.0)
    worst = 0.0
    for _ in range(100):
        rig.run(0.01)
        s = rig.snap()
        worst = max(worst, float(np.max(np.abs(s.q - hold))))
    assert worst < 0.05, worst


def test_enabled_while_the_wrist_sinks_the_arm_comes_to_rest() -> None:
    """Enabled 0.3 s after start (the disabled wrist still sinking), the arm comes to rest in hold
    within 3 s: registering the RCM becomes allowed."""
    rig = Rig()
    rig.run(0.3)
    assert rig.core.command("enable").ok
    assert rig.until(lambda: rig.core.register_allowed().ok, 3.0), rig.core.register_allowed()
