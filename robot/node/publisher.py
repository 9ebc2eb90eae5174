"""What the robot publishes: one Zenoh publisher per key, a seq per key, and whether anyone listens.

Every key the robot publishes on is declared at start with a matching listener, so the node knows,
without asking the network, which keys have a subscriber: a message nobody listens to is not built
(no snapshot, no forward kinematics, no JSON), which is most of an idle robot's publishing cost.
Events, the command log and the operating state go out whether or not anyone listens yet.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.model.actuators import ACTUATOR_NAMES
from pneuma.robot.model.rotations import quat_wxyz
from pneuma.robot.runtime.loop import TimingStats

ARM_NAMES = ["q0", "q1", "q2", "q3", "q4", "q5"]
FORCEPS_NAMES = ["q1", "q2", "q3"]
PRESSURE_NAMES = list(ACTUATOR_NAMES)
STREAMS = (
    P.ARM_MEASURED_JS,
    P.ARM_SETPOINT_JS,
    P.TOOL_MEASURED_CP,
    P.FORCEPS_MEASURED_JS,
    P.FORCEPS_MEASURED_CF,
    P.GRASP_MEASURED_CF,
    P.PIVOT_MEASURED_JS,
    P.PIVOT_SETPOINT_JS,
    P.SIM_TRUTH,
)
"""Published at the publishing rate (150 Hz), from one snapshot."""
SLOW = (P.RCM_MEASURED_CP, P.PRESSURES)
"""Published at the state rate (20 Hz), from the same snapshot."""
ALWAYS = (P.OPERATING_STATE, P.TIMING, P.EVENTS, P.COMMAND_LOG)
"""Not gated by a subscriber: few, small, and what a late subscriber's first look should find."""


def floats(a: Any) -> list[float]:
    """An array (any shape) as a flat list of Python floats."""
    return np.asarray(a, dtype=np.float64).ravel().tolist()


def loop_timing(t: TimingStats) -> P.LoopTiming:
    """The pacer's statistics as the wire's :class:`LoopTiming` (the same fields)."""
    return P.LoopTiming(
        rate_hz=t.rate_hz,
        period_s=t.period_s,
        realtime_ratio=t.realtime_ratio,
        lateness_p50_s=t.lateness_p50_s,
        lateness_p99_s=t.lateness_p99_s,
        lateness_max_s=t.lateness_max_s,
        missed_deadlines=t.missed_deadlines,
        ticks=t.ticks,
        behind=t.behind,
    )


class Outbox:
    """The robot's publishers. ``put`` takes a key's seq and sends under one lock, so the messages
    of a key leave in seq order whichever thread sends them."""

    def __init__(self, session: zenoh.Session, robot_id: str, clock: Callable[[], float]) -> None:
        self.clock = clock
        self._lock = threading.Lock()
        self._seq = dict.fromkeys((*STREAMS, *SLOW, *ALWAYS), 0)
        self._pub: dict[str, zenoh.Publisher] = {}
        self._listened: dict[str, bool] = {}
        self._listeners: list[Any] = []
        for suffix in self._seq:
            enc = zenoh.Encoding("application/json").with_schema(P.encoding_name(suffix.replace("/", ".")))
            pub = session.declare_publisher(P.key(robot_id, suffix), encoding=enc)
            self._pub[suffix] = pub
            self._listened[suffix] = False  # until its listener says (at once if matched)
            self._listeners.append(pub.declare_matching_listener(self._matching(suffix)))

    def _matching(self, suffix: str) -> Callable[[Any], None]:
        def on_status(status: Any) -> None:
            self._listened[suffix] = bool(status.matching)

        return on_status

    def listened(self, *suffixes: str) -> bool:
        """Whether any subscriber matches one of these keys (now, as Zenoh last told)."""
        return any(self._listened[s] for s in suffixes)

    def next_seq(self, suffix: str) -> int:
        return self._seq[suffix]

    def put(self, suffix: str, model: type[P.Published], stamp: float | None = None, **fields: Any) -> Any:
        """Validate and publish one message; ``stamp`` is when what it says was true (a snapshot's
        time), by default now on the robot's clock. Returns the message."""
        with self._lock:
            seq = self._seq[suffix]
            msg = model(seq=seq, stamp=self.clock() if stamp is None else stamp, **fields)
            self._seq[suffix] = seq + 1
            self._pub[suffix].put(msg.to_json())
            return msg

    def close(self) -> None:
        for obj in (*self._listeners, *self._pub.values()):
            with contextlib.suppress(zenoh.ZError):
                obj.undeclare()


def state_fields(s: Any, io_kind: str) -> dict[str, Any]:
    """The operating state's fields from a snapshot."""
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
        io=io_kind,
    )


ZERO6 = [0.0] * 6
ZERO3 = [0.0] * 3


def publish_streams(out: Outbox, s: Any, truth: Any, slow: bool) -> None:
    """The snapshot's streams that someone listens to (and, when ``slow``, the 20 Hz ones);
    ``truth``: the simulation's ground truth, or None."""
    t = s.stamp
    if out.listened(P.ARM_MEASURED_JS):
        q, qd, eff = floats(s.q), floats(s.qd), floats(s.effort)
        out.put(P.ARM_MEASURED_JS, P.JointState, t, name=ARM_NAMES, position=q, velocity=qd, effort=eff)
    if out.listened(P.ARM_SETPOINT_JS):
        sp = floats(s.q_setpoint)
        out.put(P.ARM_SETPOINT_JS, P.JointState, t, name=ARM_NAMES, position=sp, velocity=ZERO6, effort=ZERO6)
    if out.listened(P.TOOL_MEASURED_CP):
        pose = dict(position=floats(s.p_tip), orientation=floats(quat_wxyz(s.R_tip)))
        out.put(P.TOOL_MEASURED_CP, P.CartesianPose, t, **pose)
    if out.listened(P.FORCEPS_MEASURED_JS):
        fq = dict(name=FORCEPS_NAMES, position=floats(s.forceps_q), velocity=ZERO3, effort=ZERO3)
        out.put(P.FORCEPS_MEASURED_JS, P.JointState, t, **fq)
    if out.listened(P.FORCEPS_MEASURED_CF):
        valid = [bool(v) for v in s.tip_force_valid]
        out.put(
            P.FORCEPS_MEASURED_CF,
            P.ForcepsWrench,
            t,
            force=floats(s.tip_force),
            force_valid=valid,
            grasp_force=s.grasp_force,
        )
    if out.listened(P.GRASP_MEASURED_CF):
        gt = dict(
            estimated_nm=s.grasp_torque_nm,
            displayed_nm=s.displayed_torque_nm,
            gain_share=s.haptic_gain_share,
            dissipated_j=s.passivity_dissipated_j,
        )
        out.put(P.GRASP_MEASURED_CF, P.GraspTorque, t, **gt)
    if s.pivot_measured is not None and out.listened(P.PIVOT_MEASURED_JS):
        pm = floats(s.pivot_measured)
        out.put(P.PIVOT_MEASURED_JS, P.PivotState, t, position=pm, rcm_error_m=s.rcm_error_m)
    if s.pivot_setpoint is not None and out.listened(P.PIVOT_SETPOINT_JS):
        out.put(P.PIVOT_SETPOINT_JS, P.PivotState, t, position=floats(s.pivot_setpoint))
    if truth is not None:
        out.put(
            P.SIM_TRUTH,
            P.SimTruth,
            arm_position=floats(truth.arm_q_rad),
            forceps_position=floats(truth.forceps_q_rad),
            jig_force=floats(truth.jig_force_n),
            grasp_force=truth.grasp_force_n,
            grasper_torque_nm=truth.grasper_torque_nm,
            wall_force=floats(truth.wall_force_n),
        )
    if slow and out.listened(P.RCM_MEASURED_CP):
        out.put(P.RCM_MEASURED_CP, P.RcmState, t, position=None if s.rcm is None else floats(s.rcm))
    if slow and out.listened(P.PRESSURES):
        rows = np.asarray(s.pressures, dtype=np.float64).tolist()
        out.put(P.PRESSURES, P.Pressures, t, names=PRESSURE_NAMES, gauge_pa=rows)
