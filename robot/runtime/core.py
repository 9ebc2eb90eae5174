"""The robot core: operating states, modes, limits and watchdogs around the controllers.

Thread-safe: commands may arrive from network threads while the loop calls :meth:`RobotCore.tick`;
one lock serialises them. Every command returns a :class:`Result` (ok, or the reason it was
refused). Nothing here knows Zenoh.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control.actuation import arm_drive_effort
from pneuma.robot.control.arm import ArmController, YawInertiaModel
from pneuma.robot.control.calibration import calibration_kind
from pneuma.robot.control.forceps import ForcepsController, ForcepsFriction
from pneuma.robot.control.grasper import MasterController, SlaveController
from pneuma.robot.control.stability import beta_limit
from pneuma.robot.io import SAFE_VOLTS, RobotIO, SensorFrame, SimControls
from pneuma.robot.model import arm as am
from pneuma.robot.model import forceps as fm
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.robot.protocol import Instrument, Mode, State
from pneuma.robot.runtime.limits import limit_motion
from pneuma.robot.runtime.states import transition

F64 = NDArray[np.float64]
IK_EVERY_TICKS = 5
"""Pivot setpoints are solved by the inverse kinematics at 200 Hz and interpolated in joint space
between (the solver takes about 0.5 ms; 5 ms of motion at the rate limits stays within 0.1 mm of
the RCM)."""


MAX_IK_JUMP_RAD = 0.1
"""A pivot step whose joint solution moves any joint more than this in one solve (5 ms) is a
branch change of the inverse kinematics, not motion: refused, the arm holds."""


@dataclass(frozen=True)
class Result:
    ok: bool
    reason: str = ""


OK = Result(True)


@dataclass
class Snapshot:
    """What the node publishes after a tick (copies; safe to read from another thread)."""

    stamp: float
    state: State
    mode: Mode
    faults: list[str]
    last_event: str
    haptic_gain: float
    haptic_gain_max: float
    instrument: Instrument
    rcm: F64 | None
    register_allowed: Result
    commanders: list[str]
    busy: bool
    """Moving to a goal: homing, or a hold setpoint still on its way (CRTK is_busy)."""
    q: F64
    qd: F64
    effort: F64
    q_setpoint: F64
    p_tip: F64
    R_tip: F64
    pivot_measured: F64 | None
    pivot_setpoint: F64 | None
    rcm_error_m: float
    forceps_q: F64
    tip_force: F64
    tip_force_valid: NDArray[np.bool_]
    grasp_force: float
    grasp_torque_nm: float
    displayed_torque_nm: float
    pressures: F64


class RobotCore:
    def __init__(
        self,
        io: RobotIO,
        params: RobotParams = NOMINAL,
        instrument: Instrument = Instrument.WRIST_FORCEPS,
        rate_hz: float = 1000.0,
        calibrations: Mapping[str, ForcepsFriction | YawInertiaModel] | None = None,
    ) -> None:
        """``calibrations``: source (a file's path) -> a calibration its controller loads in place
        of the seeds' tables (the forceps friction of Table 1, the yaw inertia of Table 2)."""
        self.io = io
        self.p = params
        self.s = params.safety
        self.instrument = instrument
        self.dt_s = 1.0 / rate_hz
        self.lock = threading.RLock()
        friction, inertia = None, None
        self.calibrations: dict[str, str] = {}
        """Kind -> source of each calibration loaded."""
        for source, cal in (calibrations or {}).items():
            kind = calibration_kind(cal)
            if kind in self.calibrations:
                raise ValueError(f"two {kind} calibrations: {self.calibrations[kind]} and {source}")
            self.calibrations[kind] = source
            if isinstance(cal, ForcepsFriction):
                friction = cal
            else:
                inertia = cal
        self.arm = ArmController(params, self.dt_s, inertia=inertia)
        self.forceps = ForcepsController(params, self.dt_s, friction=friction)
        self.slave = SlaveController(params, self.dt_s)
        self.master = MasterController(params, self.dt_s)
        self.beta_max = beta_limit(params)
        self.master.beta = min(params.gains.grasper.beta_default_1, self.beta_max)
        self.state = State.DISABLED
        self.mode = Mode.HOLD
        self.faults: list[str] = []
        self.last_event = "started"
        self.events: list[tuple[str, str]] = []
        self.rcm: F64 | None = None
        self.commanders: set[str] = set()
        self.time_s = 0.0
        self.frame: SensorFrame | None = None
        self._last_frame_time = 0.0
        self._last_seq = -1
        self.q = np.array(params.pivot.nominal_joints_rad)
        self.qd = np.zeros(6)
        self.q_hold = self.q.copy()
        self.q_cmd = self.q.copy()
        self.qd_cmd = np.zeros(6)
        self.q_goal = self.q.copy()
        self._ik_from = self._ik_to = self.q.copy()
        self.forceps_hold = np.zeros(3)
        self.forceps_goal: F64 | None = None  # a commanded forceps pose (phi), approached at a rate
        self.forceps_phi = np.zeros(3)
        self.slave_hold = params.grasper.slave.x_s_max_m / 2.0
        self.pivot_target: F64 | None = None  # the latest accepted stream setpoint
        self.pivot_cmd: F64 | None = None  # the rate-limited one the IK follows
        self.last_servo_time: float | None = None
        self._limit_note = ""
        self._pending_servo: F64 | None = None
        self.still_s = 0.0
        self._recent_q: deque[F64] = deque(maxlen=max(2, round(params.safety.still_time_s * rate_hz)))
        self.track_bad_s = np.zeros(6)
        self.grip = 0.0
        self.volts = SAFE_VOLTS.copy()
        self.ticks = 0

    # ------------------------------------------------------------------------------ commands
    def _event(self, kind: str, detail: str = "") -> None:
        self.last_event = kind
        self.events.append((kind, detail))

    def command(self, verb: str) -> Result:
        """enable, disable, pause, resume: CRTK transitions, refused with the reason."""
        with self.lock:
            if verb == "enable" and self.state == State.FAULT:
                active = self._fault_causes()
                if active:
                    why = "; ".join(active)
                    return Result(False, f"cannot enable: the fault's cause is still there: {why}")
            target = transition(verb, self.state)
            if not isinstance(target, State):
                return Result(False, target)
            if target != self.state or verb == "enable":
                if verb == "enable" and self.state != State.ENABLED:
                    self._enter_hold()
                    self.mode = Mode.HOLD  # whatever it was doing before, it starts by holding
                    self.faults = []
                self.state = target
                self._event(verb)
            return OK

    def home(self) -> Result:
        """Move, in hold mode and within the joint speed limits, to the nominal pivot pose."""
        with self.lock:
            if self.state != State.ENABLED or self.mode != Mode.HOLD:
                return Result(
                    False,
                    f"home needs ENABLED in hold mode; the robot is {self.state.value} in {self.mode.value}",
                )
            self.q_hold = np.array(self.p.pivot.nominal_joints_rad)
            self._event("home")
            return OK

    def estop(self) -> Result:
        """Vent to the safe state at once, whatever the mode; leaves FAULT by an explicit enable."""
        with self.lock:
            self.state = State.FAULT
            self.faults = ["estop"]
            self.mode = Mode.HOLD
            self.pivot_target = None
            self._event("estop")
            return OK

    def set_mode(self, mode: Mode) -> Result:
        with self.lock:
            if self.state != State.ENABLED:
                return Result(False, f"mode changes need ENABLED; the robot is {self.state.value}")
            if mode == Mode.PIVOT:
                why = self._pivot_entry_refusal()
                if why:
                    return Result(False, why)
                self.pivot_target = self._measured_pivot()
                self.pivot_cmd = self.pivot_target.copy()
                self.last_servo_time = None
                self.q_goal = self.q_cmd.copy()
                self._ik_from, self._ik_to = self.q_goal.copy(), self.q_goal.copy()
            if mode == Mode.HOLD:
                self._enter_hold()
            if mode == Mode.HAND_GUIDE:
                self.arm.reset()
            self.mode = mode
            self._event("mode", mode.value)
            return OK

    def register_rcm(self) -> Result:
        with self.lock:
            allowed = self.register_allowed()
            if not allowed.ok:
                return allowed
            pose = am.forward(self.q, self.p.arm)
            self.rcm = pose.p_base_tip.copy()  # seed 002 2.3: the tip, by eq. (1), is the RCM
            if isinstance(self.io, SimControls):
                self.io.set_trocar(self.rcm)
            self._event("rcm_registered", ", ".join(f"{v:.4f}" for v in self.rcm))
            return OK

    def register_allowed(self) -> Result:
        if self.state != State.ENABLED:
            return Result(False, f"registering the RCM needs ENABLED; the robot is {self.state.value}")
        if self.mode not in (Mode.HOLD, Mode.HAND_GUIDE):
            return Result(False, f"registering the RCM needs hold or hand-guide mode, not {self.mode.value}")
        if self.still_s < self.s.still_time_s:  # set when the last still_time_s of joints lie in the band
            return Result(False, "the tool is moving: hold it still to register the RCM")
        return OK

    def set_haptic_gain(self, beta: float) -> Result:
        with self.lock:
            if not math.isfinite(beta) or beta < 0:
                return Result(False, f"beta must be a finite number >= 0, got {beta}")
            if beta > self.beta_max:
                return Result(
                    False,
                    f"beta {beta:g} is above the stability limit {self.beta_max:.2f} "
                    "of the bilateral loop (seed 001 section 6)",
                )
            self.master.beta = beta
            self._event("haptic_gain", f"{beta:g}")
            return OK

    def set_grip(self, closure: float) -> Result:
        with self.lock:
            self.grip = closure
            if isinstance(self.io, SimControls):  # on hardware the grip is the operator's own hand
                self.io.set_grip(closure)
            return OK

    def set_forceps(self, q_rad: F64) -> Result:
        """Move the forceps (q1, q2, q3 of seed 000 eq. (1)) to a pose, at the forceps rate limit."""
        with self.lock:
            if self.instrument != Instrument.WRIST_FORCEPS:
                return Result(
                    False, f"forceps commands need the wrist forceps; the instrument is {self.instrument}"
                )
            if self.state != State.ENABLED or self.mode not in (Mode.HOLD, Mode.PIVOT):
                return Result(
                    False,
                    f"forceps commands need ENABLED in hold or pivot mode; the robot is "
                    f"{self.state.value} in {self.mode.value}",
                )
            fp = self.p.forceps
            q = np.asarray(q_rad, dtype=float)
            d = math.degrees
            bad = [
                f"q{i + 1} {d(v):.1f} deg outside [{d(lo):.1f}, {d(hi):.1f}] deg"
                for i, (v, lo, hi) in enumerate(zip(q, fp.q_min_rad, fp.q_max_rad, strict=True))
                if not lo <= v <= hi
            ]
            if bad:
                return Result(False, "forceps pose outside its limits: " + "; ".join(bad))
            self.forceps_goal = fm.phi_from_q(q)
            self._event("forceps", ", ".join(f"{math.degrees(v):.1f}" for v in q))
            return OK

    def set_jig(self, jig: str) -> Result:
        with self.lock:
            if not isinstance(self.io, SimControls):
                return Result(False, "the force-sensor jigs exist only in simulation")
            self.io.set_jig(jig)
            self._event("jig", jig)
            return OK

    def set_hand_guide_force(self, force: F64) -> Result:
        with self.lock:
            if not isinstance(self.io, SimControls):
                return Result(False, "an applied hand-guiding force exists only in simulation")
            self.io.set_hand_guide_force(np.asarray(force, dtype=float))
            return OK

    def servo_pivot(self, position: F64, now: float | None = None) -> Result:
        """A streamed pivot setpoint. It is handed over without waiting for the control loop (a
        loop running behind must not starve the stream) and limited into the allowed set at the
        next tick, before it reaches a controller."""
        state, mode = self.state, self.mode
        if state != State.ENABLED or mode != Mode.PIVOT:
            return Result(
                False, f"servo_jp needs ENABLED in pivot mode; the robot is {state.value} in {mode.value}"
            )
        self._pending_servo = np.array(position, dtype=float)
        return OK

    def _take_servo(self, now: float) -> None:
        position, self._pending_servo = self._pending_servo, None
        if position is None or self.state != State.ENABLED or self.mode != Mode.PIVOT:
            return
        target, note = self._limit_pivot(position)
        self.pivot_target = target
        self.last_servo_time = now
        if note and note != self._limit_note:
            self._event("setpoint_limited", note)
        self._limit_note = note

    def set_commanders(self, names: set[str]) -> None:
        with self.lock:
            lost = bool(self.commanders) and not names
            self.commanders = set(names)
            if lost:
                if self.state == State.ENABLED and self.mode != Mode.HOLD:
                    self._stop_streaming("commanders_lost")
                else:
                    self._event("commanders_lost")

    # ---------------------------------------------------------------------------- internals
    def _enter_hold(self) -> None:
        self.q_hold = self.q.copy()
        self.q_cmd = self.q.copy()
        self.qd_cmd = np.zeros(6)
        self.q_goal = self.q.copy()
        self.pivot_target = None
        self.last_servo_time = None
        self.arm.reset()

    def _stop_streaming(self, why: str) -> None:
        if self.state == State.ENABLED and self.mode != Mode.HOLD:
            self.mode = Mode.HOLD
            self._enter_hold()
            self._event(why)

    def _measured_pivot(self) -> F64:
        assert self.rcm is not None
        pose = am.forward(self.q, self.p.arm)
        return pv.pivot_from_tip(self.rcm, pose.p_base_tip, pose.R_base_tip).as_array()

    def _pivot_entry_refusal(self) -> str:
        if self.rcm is None:
            return "pivot mode needs a registered RCM (register_rcm in hold or hand-guide)"
        now = pv.PivotPose.from_array(self._measured_pivot())
        bad = [v for v in pv.pivot_limit_violations(now, self.p.pivot) if not v.startswith("depth")]
        if bad:
            return "the tool is outside the pivot limits about the RCM: " + "; ".join(bad)
        return ""

    def _limit_pivot(self, target: F64) -> tuple[F64, str]:
        """Clamp into the pivot box and cone; below the minimum depth only insertion moves."""
        lim = self.p.pivot
        out = target.copy()
        notes = []
        for i, (lo, hi), name in (
            (0, lim.yaw_range_rad, "yaw"),
            (1, lim.pitch_range_rad, "pitch"),
            (3, lim.roll_range_rad, "roll"),
        ):
            if not lo <= out[i] <= hi:
                notes.append(f"{name} {out[i]:.3f} rad clamped to [{lo:.3f}, {hi:.3f}]")
                out[i] = min(max(out[i], lo), hi)
        cone = pv.cone_angle_rad(pv.PivotPose.from_array(out))
        if cone > lim.cone_half_angle_rad:
            # scale yaw and pitch together onto the cone (bisection: the cone angle is monotone in
            # the scale, not proportional to it)
            lo_k, hi_k = 0.0, 1.0
            for _ in range(40):
                k = 0.5 * (lo_k + hi_k)
                if math.acos(math.cos(k * out[0]) * math.cos(k * out[1])) > lim.cone_half_angle_rad:
                    hi_k = k
                else:
                    lo_k = k
            out[0] *= lo_k
            out[1] *= lo_k
            notes.append(
                f"shaft {math.degrees(cone):.1f} deg brought inside the "
                f"{math.degrees(lim.cone_half_angle_rad):.0f} deg cone"
            )
        d_lo, d_hi = 0.0, lim.depth_range_m[1]
        if not d_lo <= out[2] <= d_hi:
            notes.append(f"depth {out[2] * 1000:.1f} mm clamped to [0, {d_hi * 1000:.0f}] mm")
            out[2] = min(max(out[2], d_lo), d_hi)
        current = self.pivot_cmd if self.pivot_cmd is not None else out
        if min(out[2], current[2]) < lim.depth_range_m[0]:
            moved = not np.allclose(out[[0, 1, 3]], current[[0, 1, 3]], atol=1e-9)
            if moved:
                notes.append(
                    f"pivoting needs {lim.depth_range_m[0] * 1000:.0f} mm of insertion: "
                    "only the depth follows"
                )
            out[[0, 1, 3]] = current[[0, 1, 3]]
        return out, "; ".join(notes)

    def _fault_causes(self) -> list[str]:
        """The fault conditions present now (checked on the latest frame)."""
        f = self.frame
        out = []
        if f is None or self.time_s - self._last_frame_time > self.s.sensor_stale_s:
            out.append("sensor_stale: no new sensor frame")
            return out
        if float(np.max(f.pressure_gauge_pa)) > self.s.pressure_max_gauge_pa:
            i = int(np.argmax(np.max(f.pressure_gauge_pa, axis=1)))
            out.append(
                f"pressure_implausible: actuator {i} reads "
                f"{float(np.max(f.pressure_gauge_pa[i])) / 1e3:.0f} kPa"
            )
        gap = np.abs(f.arm_encoder_rad - f.arm_pot_rad)
        if float(np.max(gap)) > self.s.encoder_pot_disagreement_rad:
            j = int(np.argmax(gap))
            apart = math.degrees(gap[j])
            out.append(f"encoder_pot_disagree: q{j} encoder and potentiometer {apart:.1f} deg apart")
        return out

    def _fault(self, causes: list[str]) -> None:
        if self.state != State.FAULT:
            self.state = State.FAULT
            self.mode = Mode.HOLD
            self.pivot_target = None
            self._event("fault", "; ".join(causes))
        for c in causes:
            if c not in self.faults:
                self.faults.append(c)

    # ---------------------------------------------------------------------------------- tick
    def tick(self, now: float) -> None:
        """One control period: watchdogs, setpoints, limits, controllers, IO."""
        with self.lock:
            self.time_s = now
            self.ticks += 1
            # DISABLED: valves closed (the chambers keep their air); FAULT: the dump valve vents
            idle = self.state in (State.DISABLED, State.FAULT)
            vent = self.state == State.FAULT
            if self.frame is not None:
                causes = self._fault_causes()
                if causes and self.state in (State.ENABLED, State.PAUSED):
                    self._fault(causes)
                    idle = vent = True
                self._take_servo(now)
                self._servo_watchdog(now)
                self.volts = SAFE_VOLTS.copy() if idle else self._control(self.frame)
            frame = self.io.exchange(SAFE_VOLTS if idle else self.volts, vent)
            if frame is not None and frame.seq != self._last_seq:
                self._last_seq = frame.seq
                self._last_frame_time = now
                self._update_measurements(frame)
            if idle:
                self._reset_controllers()

    def _servo_watchdog(self, now: float) -> None:
        if (
            self.state == State.ENABLED
            and self.mode == Mode.PIVOT
            and self.last_servo_time is not None
            and now - self.last_servo_time > self.s.servo_timeout_s
        ):
            self._stop_streaming("servo_timeout")

    def _reset_controllers(self) -> None:
        self.arm.reset()
        self.forceps.reset()
        self.slave.reset()
        self.master.reset()
        self.q_hold = self.q.copy()
        self.q_cmd = self.q.copy()
        self.qd_cmd = np.zeros(6)
        self.forceps_hold = self.forceps_phi.copy()
        self.forceps_goal = None

    def _update_measurements(self, f: SensorFrame) -> None:
        q_new = f.arm_encoder_rad.copy()
        self.qd = (q_new - self.q) / self.dt_s if self.frame is not None else np.zeros(6)
        self.q = q_new
        self.frame = f
        self._recent_q.append(q_new)
        window = np.array(self._recent_q)
        span = float(np.max(window.max(axis=0) - window.min(axis=0)))
        full = len(self._recent_q) == self._recent_q.maxlen
        self.still_s = self.s.still_time_s if (full and span < self.s.still_band_rad) else 0.0
        self.forceps_phi = self.forceps.measured_phi(f.forceps_pot_m)

    def _arm_setpoint(self) -> tuple[F64, bool]:
        if self.mode == Mode.HAND_GUIDE:
            return self.q.copy(), True
        if self.state == State.PAUSED:
            self.q_goal = self.q_cmd.copy()  # paused: stop where the setpoint is, keep position
            self.qd_cmd = np.zeros(6)
        elif self.mode == Mode.PIVOT and self.pivot_target is not None and self.rcm is not None:
            self._advance_pivot()
        else:
            self.q_goal = self.q_hold.copy()
        lim = self.p.arm.limits
        self.q_cmd, self.qd_cmd = limit_motion(
            self.q_cmd,
            self.qd_cmd,
            self.q_goal,
            np.asarray(lim.qd_max_rad_s),
            np.asarray(lim.qdd_max_rad_s2),
            self.dt_s,
        )
        m = self.s.joint_limit_margin_rad
        self.q_cmd = np.clip(self.q_cmd, np.asarray(lim.q_min_rad) + m, np.asarray(lim.q_max_rad) - m)
        return self.q_cmd.copy(), False

    def _advance_pivot(self) -> None:
        """Rate-limit the pivot setpoint, and solve it every IK_EVERY_TICKS ticks."""
        assert self.pivot_target is not None and self.pivot_cmd is not None and self.rcm is not None
        rate = (
            np.array(
                [
                    self.s.pivot_rate_rad_s,
                    self.s.pivot_rate_rad_s,
                    self.s.insertion_rate_m_s,
                    self.s.pivot_rate_rad_s,
                ]
            )
            * self.dt_s
        )
        self.pivot_cmd = self.pivot_cmd + np.clip(self.pivot_target - self.pivot_cmd, -rate, rate)
        phase = self.ticks % IK_EVERY_TICKS
        if phase:
            # between solves the goal moves on toward the last solution, so that it is continuous
            self.q_goal = self._ik_from + (self._ik_to - self._ik_from) * (phase / IK_EVERY_TICKS)
            return
        self.q_goal = self._ik_to.copy()
        sol = pv.solve(self.rcm, pv.PivotPose.from_array(self.pivot_cmd), self.p, q_seed=self.q_goal)
        jump = float(np.max(np.abs(sol.ik.joints_rad - self.q_goal)))
        reason = sol.ik.reason
        if sol.ik.reachable and jump > MAX_IK_JUMP_RAD:
            reason = (
                f"the inverse kinematics would jump {math.degrees(jump):.0f} deg to another "
                "branch (a singular or boundary pose)"
            )
        if sol.ik.reachable and not reason:
            self._ik_from, self._ik_to = self.q_goal.copy(), sol.ik.joints_rad
        else:
            self._event("setpoint_refused", reason)
            self.pivot_target = self.pivot_cmd = self._measured_pivot()

    def _control(self, f: SensorFrame) -> F64:
        volts = SAFE_VOLTS.copy()
        q_ref, compliant = self._arm_setpoint()
        self._tracking_watchdog(q_ref, compliant)
        volts[:6] = self.arm.step(f.arm_encoder_rad, f.pressure_gauge_pa, q_ref, compliant=compliant)
        teleop = self.mode == Mode.TELEOP and self.state == State.ENABLED
        x_m = f.master_encoder_m
        if self.instrument == Instrument.WRIST_FORCEPS:
            if self.forceps_goal is not None and self.state == State.ENABLED:
                step = self.s.forceps_rate_rad_s * self.dt_s
                self.forceps_hold = self.forceps_hold + np.clip(
                    self.forceps_goal - self.forceps_hold, -step, step
                )
            q_ref_f = fm.q_from_phi(self.forceps_hold)
            if teleop:  # the handle closes the jaws: opening from its maximum to closed
                opening = self.p.forceps.q_max_rad[2] * (1.0 - x_m / self.p.grasper.master.x_m_max_m)
                q_ref_f = np.array([0.0, 0.0, max(opening, 0.0)])
            volts[6:9] = self.forceps.step(f.forceps_pot_m, f.pressure_gauge_pa, q_ref_f)
        else:
            x_sr = self.slave_hold
            if teleop:
                x_sr = self.p.grasper.alpha_1 * self.master.filtered_x_m(x_m)  # eq. (13)
                if self.slave.tau_ext_nm > self.s.grasp_torque_max_nm:  # do not close further
                    x_sr = min(x_sr, f.grasper_encoder_m)
            volts[9] = self.slave.step(f.grasper_encoder_m, f.pressure_gauge_pa, x_sr)
            tau = self.slave.tau_ext_nm if teleop else 0.0
            volts[10] = self.master.step(x_m, f.pressure_gauge_pa, tau)
        return volts

    def _tracking_watchdog(self, q_ref: F64, compliant: bool) -> None:
        if compliant:
            self.track_bad_s[:] = 0.0
            return
        bad = np.abs(q_ref - self.q) > self.s.tracking_error_rad
        self.track_bad_s = np.where(bad, self.track_bad_s + self.dt_s, 0.0)
        if np.any(self.track_bad_s > self.s.tracking_error_time_s):
            j = int(np.argmax(self.track_bad_s))
            off = math.degrees(abs(q_ref[j] - self.q[j]))
            self._fault([f"tracking_error: q{j} {off:.0f} deg from its setpoint"])

    # ------------------------------------------------------------------------------ snapshot
    def _busy(self) -> bool:
        if self.state != State.ENABLED:
            return False
        if self.mode == Mode.PIVOT:
            return True
        if self.mode == Mode.HOLD:
            # the setpoint moves (within the joint speed limits) toward the hold goal until it is there
            return bool(np.max(np.abs(self.q_cmd - self.q_hold)) > 1e-4 or np.max(np.abs(self.qd_cmd)) > 1e-3)
        return False

    def take_events(self) -> list[tuple[str, str]]:
        """The events since the last call (kind, detail), for publishing."""
        with self.lock:
            events, self.events = self.events, []
            return events

    def snapshot(self) -> Snapshot:
        """The state to publish (taken at the publishing rate, not every tick)."""
        with self.lock:
            return self._snapshot()

    def _snapshot(self) -> Snapshot:
        f = self.frame
        pose = am.forward(self.q, self.p.arm)
        pivot_m = pivot_s = None
        rcm_err = 0.0
        if self.rcm is not None:
            pivot_m = pv.pivot_from_tip(self.rcm, pose.p_base_tip, pose.R_base_tip).as_array()
            rcm_err = pv.rcm_error_m(self.rcm, pose.p_base_tip, pose.R_base_tip)
            if self.mode == Mode.PIVOT and self.pivot_cmd is not None:
                pivot_s = self.pivot_cmd.copy()
        est = self.forceps.estimate
        pressures = f.pressure_gauge_pa.copy() if f is not None else np.zeros((11, 2))
        effort = arm_drive_effort(pressures, self.p)
        x_m = f.master_encoder_m if f is not None else 0.0
        return Snapshot(
            stamp=self.time_s,
            state=self.state,
            mode=self.mode,
            faults=list(self.faults),
            last_event=self.last_event,
            haptic_gain=self.master.beta,
            haptic_gain_max=self.beta_max,
            instrument=self.instrument,
            rcm=None if self.rcm is None else self.rcm.copy(),
            register_allowed=self.register_allowed(),
            commanders=sorted(self.commanders),
            busy=self._busy(),
            q=self.q.copy(),
            qd=self.qd.copy(),
            effort=effort,
            q_setpoint=self.q_cmd.copy(),
            p_tip=pose.p_base_tip,
            R_tip=pose.R_base_tip,
            pivot_measured=pivot_m,
            pivot_setpoint=pivot_s,
            rcm_error_m=rcm_err,
            forceps_q=fm.q_from_phi(self.forceps_phi),
            tip_force=est.tip.force_n.copy(),
            tip_force_valid=est.tip.valid.copy(),
            grasp_force=float(-est.grasp_force_n),
            grasp_torque_nm=float(self.slave.tau_ext_nm),
            displayed_torque_nm=float(self.master.displayed_torque_nm(x_m, pressures)),
            pressures=pressures,
        )
