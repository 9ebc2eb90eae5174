"""RobotNode: publishes the robot's state on Zenoh and takes its commands.

Commands arrive on queryables (``cmd/<verb>``) and are answered with a :class:`Reply`: ok with the
new operating state, or an error reply saying why. The pivot stream (``pivot/servo_jp``) is a
subscription; a malformed or stale message is dropped and counted in an ``events`` message. The
commanders' liveliness tokens (``commanders/<name>``) tell the robot who is there.
"""

from __future__ import annotations

import contextlib
import threading
import time
from typing import Any

import numpy as np
import zenoh
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.model.actuators import ACTUATOR_NAMES
from pneuma.robot.model.pivot import default_rcm
from pneuma.robot.model.rotations import quat_wxyz
from pneuma.robot.model.urdf import build_urdf
from pneuma.robot.runtime.core import Result, RobotCore, Snapshot
from pneuma.robot.runtime.loop import Pacer

ARM_NAMES = ["q0", "q1", "q2", "q3", "q4", "q5"]
FORCEPS_NAMES = ["q1", "q2", "q3"]
PRESSURE_NAMES = list(ACTUATOR_NAMES)


def _list(a: Any) -> list[float]:
    return [float(x) for x in np.asarray(a).ravel()]


class RobotNode:
    def __init__(
        self,
        core: RobotCore,
        robot_id: str,
        session: zenoh.Session,
        pacer: Pacer,
        publish_hz: float = 150.0,
        state_hz: float = 20.0,
    ) -> None:
        self.core = core
        self.id = P.check_robot_id(robot_id)
        self.pacer = pacer
        self.publish_period = 1.0 / publish_hz
        self.state_every = max(1, round(publish_hz / state_hz))
        self.session = session
        self._seq: dict[str, int] = {}
        self._put_lock = threading.Lock()
        self._servo_wall = 0.0
        self._pub: dict[str, zenoh.Publisher] = {}
        self.dropped = 0
        self._servo_seq = -1
        self._stop = threading.Event()
        self.alive = self.session.liveliness().declare_token(P.key(self.id, P.ALIVE))
        self._queryable = self.session.declare_queryable(P.key(self.id, P.CMD, "*"), self._on_command)
        self.publish_hz = publish_hz
        self._info: str | None = None
        self._info_queryable = self.session.declare_queryable(P.key(self.id, P.INFO), self._on_info)
        self._servo_sub = self.session.declare_subscriber(P.key(self.id, P.PIVOT_SERVO_JP), self._on_servo)
        self._commanders: set[str] = set()
        self._cmd_lock = threading.Lock()
        self._live_sub = self.session.liveliness().declare_subscriber(
            P.key(self.id, P.COMMANDERS, "*"), self._on_commander, history=True
        )
        self._thread = threading.Thread(target=self._publish_loop, name="pneuma-publish", daemon=True)

    # --------------------------------------------------------------------------------- inbound
    def _on_command(self, query: zenoh.Query) -> None:
        verb = str(query.key_expr).rsplit("/", 1)[-1]
        payload = query.payload.to_bytes() if query.payload is not None else None
        try:
            result = self.handle(verb, payload)
        except Exception as exc:  # never let a bad query kill the node
            result = Result(False, f"internal error handling {verb}: {exc}")
        who = "unknown"
        if query.attachment is not None:
            who = query.attachment.to_bytes().decode("utf-8", "replace")[:200] or "unknown"
        self._put(
            P.COMMAND_LOG,
            P.CommandLog,
            verb=verb[:64],
            payload=(payload or b"").decode("utf-8", "replace")[:2000],
            who=who,
            ok=result.ok,
            reason="" if result.ok else result.reason,
        )
        reply = P.Reply(ok=result.ok, error=None if result.ok else result.reason, state=self._state_msg())
        enc = zenoh.Encoding("application/json").with_schema(P.encoding_name("reply"))
        if result.ok:
            query.reply(query.key_expr, reply.to_json(), encoding=enc)
        else:
            query.reply_err(reply.to_json(), encoding=enc)

    def info(self) -> P.RobotInfo:
        p = self.core.p
        lim = p.pivot
        return P.RobotInfo(
            robot_id=self.id,
            io=self.core.io.kind,
            instrument=self.core.instrument,
            rate_hz=self.pacer.rate_hz,
            publish_hz=self.publish_hz,
            arm_joint_names=ARM_NAMES,
            forceps_joint_names=FORCEPS_NAMES,
            pivot_limits=P.PivotLimits(
                yaw_rad=list(lim.yaw_range_rad),
                pitch_rad=list(lim.pitch_range_rad),
                depth_m=list(lim.depth_range_m),
                roll_rad=list(lim.roll_range_rad),
                cone_half_angle_rad=lim.cone_half_angle_rad,
            ),
            haptic_gain_max=self.core.beta_max,
            default_rcm_m=_list(default_rcm(p)),
            servo_timeout_s=self.core.s.servo_timeout_s,
            urdf=build_urdf(p),
            calibrations=dict(self.core.calibrations),
        )

    def _on_info(self, query: zenoh.Query) -> None:
        if self._info is None:
            self._info = self.info().to_json()
        enc = zenoh.Encoding("application/json").with_schema(P.encoding_name("robot_info"))
        query.reply(query.key_expr, self._info, encoding=enc)

    def handle(self, verb: str, payload: bytes | None) -> Result:
        """Decode and run one command; refusals and malformed payloads come back as reasons."""
        model = P.COMMANDS.get(verb)
        if model is None:
            return Result(False, f"unknown command {verb!r}; commands: {', '.join(P.COMMANDS)}")
        try:
            msg = P.decode(model, payload)
        except P.ProtocolError as exc:
            return Result(False, f"{verb} payload: {exc}")
        core = self.core
        if verb in ("enable", "disable", "pause", "resume"):
            return core.command(verb)
        if verb == "estop":
            return core.estop()
        if verb == "home":
            return core.home()
        if verb == "register_rcm":
            return core.register_rcm()
        if isinstance(msg, P.ModeCmd):
            return core.set_mode(msg.mode)
        if isinstance(msg, P.HapticGainCmd):
            return core.set_haptic_gain(msg.beta)
        if isinstance(msg, P.HandGuideForceCmd):
            return core.set_hand_guide_force(np.array(msg.force))
        if isinstance(msg, P.GripCmd):
            return core.set_grip(msg.closure)
        if isinstance(msg, P.ForcepsCmd):
            return core.set_forceps(np.array(msg.q_rad))
        if isinstance(msg, P.JigCmd):
            return core.set_jig(msg.jig)
        return Result(False, f"unhandled command {verb}")

    def _on_servo(self, sample: zenoh.Sample) -> None:
        try:
            msg = P.decode(P.ServoPivot, sample.payload.to_bytes())
        except P.ProtocolError as exc:
            self._drop(f"servo_jp: {exc}")
            return
        now = time.monotonic()
        restarted = now - self._servo_wall > self.core.s.servo_timeout_s  # a new stream may restart at 0
        if msg.seq <= self._servo_seq and not restarted:
            self._drop(f"servo_jp: seq {msg.seq} not after {self._servo_seq} (stale or repeated)")
            return
        self._servo_seq = msg.seq
        self._servo_wall = now
        result = self.core.servo_pivot(np.array(msg.position))
        if not result.ok:
            self._drop(f"servo_jp: {result.reason}")

    def _drop(self, detail: str) -> None:
        self.dropped += 1
        self._put(P.EVENTS, P.Event, kind="dropped", detail=f"{detail} (dropped so far: {self.dropped})")

    def _on_commander(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._cmd_lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._commanders.discard(name)
            else:
                self._commanders.add(name)
            names = set(self._commanders)
        self.core.set_commanders(names)

    # -------------------------------------------------------------------------------- outbound
    def _put(self, suffix: str, model: type[P.Published], stamp: float | None = None, **fields: Any) -> None:
        """Publish one message; the seq is taken and the message sent under one lock per node, so
        messages of a key leave in seq order whichever thread sends them. ``stamp`` is when what it
        says was true (a snapshot's time); by default, now on the robot's clock."""
        k = P.key(self.id, suffix)
        with self._put_lock:
            seq = self._seq.get(k, 0)
            self._seq[k] = seq + 1
            msg = model(seq=seq, stamp=self.core.time_s if stamp is None else stamp, **fields)
            pub = self._pub.get(k)
            if pub is None:
                name = suffix.replace("/", ".")
                pub = self.session.declare_publisher(
                    k, encoding=zenoh.Encoding("application/json").with_schema(P.encoding_name(name))
                )
                self._pub[k] = pub
            pub.put(msg.to_json())

    def _state_fields(self, s: Snapshot) -> dict[str, Any]:
        return dict(
            state=s.state,
            is_homed=True,
            is_busy=s.busy,
            mode=s.mode,
            faults=s.faults,
            last_event=s.last_event,
            haptic_gain=s.haptic_gain,
            haptic_gain_max=s.haptic_gain_max,
            instrument=s.instrument,
            rcm_registered=s.rcm is not None,
            register_rcm_allowed=s.register_allowed.ok,
            register_rcm_reason=s.register_allowed.reason,
            commanders=s.commanders,
            io=self.core.io.kind,
        )

    def _state_msg(self) -> P.OperatingState:
        s = self.core.snapshot()
        k = P.key(self.id, P.OPERATING_STATE)
        return P.OperatingState(seq=self._seq.get(k, 0), stamp=s.stamp, **self._state_fields(s))

    def publish(self, n: int) -> None:
        for kind, detail in self.core.take_events():
            self._put(P.EVENTS, P.Event, kind=kind, detail=detail)
        s = self.core.snapshot()  # what it says, stamped with its time (not the moment it is sent)
        zero6 = [0.0] * 6
        self._put(
            P.ARM_MEASURED_JS,
            P.JointState,
            stamp=s.stamp,
            name=ARM_NAMES,
            position=_list(s.q),
            velocity=_list(s.qd),
            effort=_list(s.effort),
        )
        self._put(
            P.ARM_SETPOINT_JS,
            P.JointState,
            stamp=s.stamp,
            name=ARM_NAMES,
            position=_list(s.q_setpoint),
            velocity=zero6,
            effort=zero6,
        )
        self._put(
            P.TOOL_MEASURED_CP,
            P.CartesianPose,
            stamp=s.stamp,
            position=_list(s.p_tip),
            orientation=_list(quat_wxyz(s.R_tip)),
        )
        self._put(
            P.FORCEPS_MEASURED_JS,
            P.JointState,
            stamp=s.stamp,
            name=FORCEPS_NAMES,
            position=_list(s.forceps_q),
            velocity=[0.0] * 3,
            effort=[0.0] * 3,
        )
        self._put(
            P.FORCEPS_MEASURED_CF,
            P.ForcepsWrench,
            stamp=s.stamp,
            force=_list(s.tip_force),
            force_valid=[bool(v) for v in s.tip_force_valid],
            grasp_force=s.grasp_force,
        )
        self._put(
            P.GRASP_MEASURED_CF,
            P.GraspTorque,
            stamp=s.stamp,
            estimated_nm=s.grasp_torque_nm,
            displayed_nm=s.displayed_torque_nm,
        )
        if s.pivot_measured is not None:
            self._put(
                P.PIVOT_MEASURED_JS,
                P.PivotState,
                stamp=s.stamp,
                position=_list(s.pivot_measured),
                rcm_error_m=s.rcm_error_m,
            )
        if s.pivot_setpoint is not None:
            self._put(P.PIVOT_SETPOINT_JS, P.PivotState, stamp=s.stamp, position=_list(s.pivot_setpoint))
        truth = self.core.io.truth()
        if truth is not None:
            self._put(
                P.SIM_TRUTH,
                P.SimTruth,
                arm_position=_list(truth.arm_q_rad),
                forceps_position=_list(truth.forceps_q_rad),
                jig_force=_list(truth.jig_force_n),
                grasp_force=truth.grasp_force_n,
                grasper_torque_nm=truth.grasper_torque_nm,
                wall_force=_list(truth.wall_force_n),
            )
        if n % self.state_every == 0:
            self._put(P.OPERATING_STATE, P.OperatingState, stamp=s.stamp, **self._state_fields(s))
            self._put(
                P.RCM_MEASURED_CP, P.RcmState, stamp=s.stamp, position=None if s.rcm is None else _list(s.rcm)
            )
            self._put(
                P.PRESSURES,
                P.Pressures,
                stamp=s.stamp,
                names=PRESSURE_NAMES,
                gauge_pa=[_list(row) for row in s.pressures],
            )
        if n % (self.state_every * 10) == 0:
            t = self.pacer.stats()
            self._put(
                P.TIMING,
                P.Timing,
                rate_hz=t.rate_hz,
                period_s=t.period_s,
                p99_lateness_s=t.p99_lateness_s,
                max_lateness_s=t.max_lateness_s,
                missed_deadlines=t.missed_deadlines,
                ticks=t.ticks,
            )

    def _publish_loop(self) -> None:
        n = 0
        next_due = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now < next_due:
                time.sleep(next_due - now)
                continue
            next_due = max(next_due + self.publish_period, now)
            try:
                self.publish(n)
            except zenoh.ZError:
                if self._stop.is_set():
                    return
                raise
            n += 1

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)
        for obj in (self._queryable, self._info_queryable, self._servo_sub, self._live_sub, self.alive):
            with contextlib.suppress(zenoh.ZError):
                obj.undeclare()
