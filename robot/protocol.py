"""Every message that crosses Zenoh, and every key it travels on: the robot's wire contract.

JSON payloads in SI units (radians, metres, newtons, seconds), each tagged with a Zenoh encoding
``application/json;pneuma.<message>/<version>``. What the robot publishes carries ``seq`` (a
monotonic sequence number per key) and ``stamp`` (seconds, the robot's clock, when what it says was
true: the control tick its snapshot was taken at, not the moment it was sent); a setpoint stream sent
to it carries ``seq``. Names follow CRTK where CRTK has one (``measured_js``, ``setpoint_js``,
``measured_cp``, ``measured_cf``, ``servo_jp``, operating states and their commands).

Inbound messages are validated strictly: unknown fields, wrong types, NaN or infinite numbers and
out-of-range values are refused with a message that says what was wrong and what is valid.

Keys (``<id>`` is the robot's id, e.g. ``arm1``):

=================================  =========  ==============================================
key                                direction  message
=================================  =========  ==============================================
pneuma/<id>/alive                  liveliness present while the robot process runs
pneuma/<id>/operating_state        robot ->   OperatingState
pneuma/<id>/arm/measured_js        robot ->   JointState (q0..q5)
pneuma/<id>/arm/setpoint_js        robot ->   JointState
pneuma/<id>/tool/measured_cp       robot ->   CartesianPose (tool tip in ``base``)
pneuma/<id>/rcm/measured_cp        robot ->   RcmState
pneuma/<id>/pivot/measured_js      robot ->   PivotState [yaw, pitch, depth, roll]
pneuma/<id>/pivot/setpoint_js      robot ->   PivotState
pneuma/<id>/forceps/measured_js    robot ->   JointState (q1, q2, q3 of seed 000)
pneuma/<id>/forceps/measured_cf    robot ->   ForcepsWrench
pneuma/<id>/grasp/measured_cf      robot ->   GraspTorque
pneuma/<id>/pressures              robot ->   Pressures (chambers, gauge)
pneuma/<id>/sim/truth              robot ->   SimTruth (simulated IO only)
pneuma/<id>/timing                 robot ->   Timing
pneuma/<id>/events                 robot ->   Event (refusals, dropped messages, timeouts)
pneuma/<id>/command_log            robot ->   CommandLog (every command, who sent it, its result)
pneuma/<id>/info                   queryable  RobotInfo (limits, instrument, URDF)
pneuma/<id>/pivot/servo_jp         -> robot   ServoPivot (a stream)
pneuma/<id>/cmd/<verb>             queryable  see COMMANDS; replies Reply
pneuma/<id>/commanders/<name>      liveliness a commander's presence (console, script)
pneuma/<id>/replay/control         queryable  ReplayControl; replies ReplayStatus (``pneuma replay`` only)
pneuma/<id>/replay/status          replay ->  ReplayStatus, ~5 Hz (``pneuma replay`` only)
=================================  =========  ==============================================

A command query may carry an attachment: the UTF-8 name of who sent it (``console:alice``), which the
robot repeats in its ``command_log``.

The HTTP API of the console (``pneuma server``) speaks the same messages plus the request and response
bodies at the end of this module.
"""

from __future__ import annotations

import json
import math
from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

PREFIX = "pneuma"
SCHEMA_VERSION = 1


# ------------------------------------------------------------------------------------------- keys
def key(robot_id: str, *parts: str) -> str:
    """``pneuma/<id>/<parts...>``; ids are letters, digits, '_' and '-'."""
    check_robot_id(robot_id)
    return "/".join((PREFIX, robot_id, *parts))


def check_robot_id(robot_id: str) -> str:
    if not robot_id or not all(c.isalnum() or c in "_-" for c in robot_id):
        raise ValueError(f"robot id {robot_id!r}: use letters, digits, '_' or '-'")
    return robot_id


ALIVE = "alive"
OPERATING_STATE = "operating_state"
ARM_MEASURED_JS = "arm/measured_js"
ARM_SETPOINT_JS = "arm/setpoint_js"
TOOL_MEASURED_CP = "tool/measured_cp"
RCM_MEASURED_CP = "rcm/measured_cp"
PIVOT_MEASURED_JS = "pivot/measured_js"
PIVOT_SETPOINT_JS = "pivot/setpoint_js"
FORCEPS_MEASURED_JS = "forceps/measured_js"
FORCEPS_MEASURED_CF = "forceps/measured_cf"
GRASP_MEASURED_CF = "grasp/measured_cf"
PRESSURES = "pressures"
SIM_TRUTH = "sim/truth"
TIMING = "timing"
EVENTS = "events"
COMMAND_LOG = "command_log"
INFO = "info"
PIVOT_SERVO_JP = "pivot/servo_jp"
CMD = "cmd"
COMMANDERS = "commanders"
ALIVE_WILDCARD = f"{PREFIX}/*/{ALIVE}"


def encoding_name(message: str) -> str:
    """The encoding schema tag: ``pneuma.<message>/<version>``."""
    return f"{PREFIX}.{message}/{SCHEMA_VERSION}"


# -------------------------------------------------------------------------------------- enums
class State(StrEnum):
    """CRTK operating states."""

    DISABLED = "DISABLED"
    ENABLED = "ENABLED"
    PAUSED = "PAUSED"
    FAULT = "FAULT"


class Mode(StrEnum):
    """What the robot does while ENABLED."""

    HOLD = "hold"
    """Keep the current position."""
    HAND_GUIDE = "hand-guide"
    """Gravity compensation only: the arm is moved by hand."""
    PIVOT = "pivot"
    """Follow streamed pivot setpoints about the registered RCM."""
    TELEOP = "teleop"
    """The instrument (forceps or grasper) follows the master handle."""


class Instrument(StrEnum):
    WRIST_FORCEPS = "wrist-forceps"
    GRASPER = "grasper"


# ---------------------------------------------------------------------------------- base types
Finite = Annotated[float, Field(allow_inf_nan=False)]


class Message(BaseModel):
    """Strict, frozen: unknown fields, wrong types and non-finite numbers are errors."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    def to_json(self) -> str:
        return self.model_dump_json()


class Published(Message):
    seq: int = Field(ge=0, description="Monotonic per key, from 0 at process start.")
    stamp: Finite = Field(description="Robot clock, s: when what the message says was true.")


# -------------------------------------------------------------------------------- robot -> out
class OperatingState(Published):
    state: State
    is_homed: bool
    is_busy: bool
    mode: Mode
    faults: list[str]
    last_event: str
    """The latest notable thing: e.g. 'servo_timeout', 'commanders_lost', 'estop'."""
    haptic_gain: Finite
    haptic_gain_max: Finite
    """The stability limit of seed 001 section 6 (robot.control.stability)."""
    instrument: Instrument
    rcm_registered: bool
    register_rcm_allowed: bool
    register_rcm_reason: str
    """Why registering is not allowed now (empty when it is)."""
    commanders: list[str]
    io: Literal["sim", "device", "replay"]


class JointState(Published):
    name: list[str]
    position: list[Finite]
    velocity: list[Finite]
    effort: list[Finite]


class CartesianPose(Published):
    frame: str = "base"
    position: list[Finite] = Field(min_length=3, max_length=3)
    orientation: list[Finite] = Field(min_length=4, max_length=4, description="Quaternion wxyz.")


class RcmState(Published):
    frame: str = "base"
    position: list[Finite] | None = Field(default=None, description="The registered RCM, m, or null.")


class PivotState(Published):
    position: list[Finite] = Field(min_length=4, max_length=4, description="[yaw, pitch, depth, roll]")
    rcm_error_m: Finite = 0.0
    """Distance of the shaft line from the RCM (measured only)."""


class ForcepsWrench(Published):
    frame: str = "forceps"
    """Seed 000 Fig. 4: x along the shaft, z where q1 bends, y where q2 bends
    (``robot.model.forceps.R_TOOL_FORCEPS`` turns it into ``tool_tip``)."""
    force: list[Finite] = Field(min_length=3, max_length=3, description="Estimated tip force, N.")
    force_valid: list[bool] = Field(min_length=3, max_length=3)
    """False where eq. (8) of seed 000 is singular for that component (the value is then 0)."""
    grasp_force: Finite


class GraspTorque(Published):
    estimated_nm: Finite
    displayed_nm: Finite
    """The torque the master handle displays (beta x estimated, through eq. (2))."""


class Pressures(Published):
    names: list[str]
    gauge_pa: list[list[Finite]]
    """Per actuator [chamber a, chamber b] (the bellows has only a)."""


class SimTruth(Published):
    arm_position: list[Finite]
    forceps_position: list[Finite]
    jig_force: list[Finite]
    """The force the forceps tip applies to the jig, forceps frame (as ForcepsWrench)."""
    grasp_force: Finite
    grasper_torque_nm: Finite
    wall_force: list[Finite]


class Timing(Published):
    rate_hz: Finite
    period_s: Finite
    """Mean period over the last window."""
    p99_lateness_s: Finite
    max_lateness_s: Finite
    missed_deadlines: int
    ticks: int


class Event(Published):
    kind: str
    detail: str


class CommandLog(Published):
    """One command the robot received: what, from whom, and what came of it."""

    verb: str
    payload: str
    """The payload as received (JSON text, possibly malformed)."""
    who: str
    ok: bool
    reason: str = ""


class PivotLimits(Message):
    yaw_rad: list[Finite] = Field(min_length=2, max_length=2)
    pitch_rad: list[Finite] = Field(min_length=2, max_length=2)
    depth_m: list[Finite] = Field(min_length=2, max_length=2)
    roll_rad: list[Finite] = Field(min_length=2, max_length=2)
    cone_half_angle_rad: Finite


class RobotInfo(Message):
    """What a robot is: asked once by whoever connects (queryable ``info``)."""

    schema_version: int = SCHEMA_VERSION
    robot_id: str
    io: Literal["sim", "device", "replay"]
    instrument: Instrument
    rate_hz: Finite
    publish_hz: Finite
    arm_joint_names: list[str]
    forceps_joint_names: list[str]
    pivot_limits: PivotLimits
    haptic_gain_max: Finite
    default_rcm_m: list[Finite] = Field(min_length=3, max_length=3)
    servo_timeout_s: Finite
    urdf: str
    """The arm with its instrument, as built from the robot's parameters."""
    calibrations: dict[str, str] = {}
    """Kind (``forceps_friction``, ``yaw_inertia``) -> the file each loaded calibration came from;
    a kind not here uses the seeds' table (Table 1 of seed 000, Table 2 of seed 002)."""


# --------------------------------------------------------------------------------- -> robot in
class ServoPivot(Message):
    seq: int = Field(ge=0)
    position: list[Finite] = Field(min_length=4, max_length=4, description="[yaw, pitch, depth, roll]")


class ModeCmd(Message):
    mode: Annotated[Mode, Field(strict=False)]
    """One of hold, hand-guide, pivot, teleop."""


class HapticGainCmd(Message):
    beta: Finite = Field(ge=0.0)


class HandGuideForceCmd(Message):
    force: list[Finite] = Field(min_length=3, max_length=3, description="N, base frame (simulation)")

    @field_validator("force")
    @classmethod
    def _bounded(cls, v: list[float]) -> list[float]:
        if any(abs(x) > 50.0 for x in v):
            raise ValueError("each component must be within +/-50 N")
        return v


class ForcepsCmd(Message):
    q_rad: list[Finite] = Field(min_length=3, max_length=3, description="q1, q2, q3 of seed 000 eq. (1)")


class JigCmd(Message):
    jig: Literal["none", "z", "y", "grasp"]
    """Simulation: the force-sensor jig of seed 000 4.2 at the forceps."""


class GripCmd(Message):
    closure: Finite = Field(ge=0.0, le=1.0)


class Empty(Message):
    pass


COMMANDS: dict[str, type[Message]] = {
    "enable": Empty,
    "disable": Empty,
    "pause": Empty,
    "resume": Empty,
    "estop": Empty,
    "home": Empty,
    "register_rcm": Empty,
    "mode": ModeCmd,
    "haptic_gain": HapticGainCmd,
    "hand_guide_force": HandGuideForceCmd,
    "grip": GripCmd,
    "forceps": ForcepsCmd,
    "sim_jig": JigCmd,
}
"""Command verbs (``pneuma/<id>/cmd/<verb>``) and their payloads; no payload means ``{}``."""


class Reply(Message):
    ok: bool
    error: str | None = None
    """Why the command was refused or malformed, with what would be valid."""
    state: OperatingState | None = None


# ----------------------------------------------------------------------------------- decoding
class ProtocolError(ValueError):
    """A payload that does not fit its message: says what was wrong and what is valid."""


def describe_validation(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors():
        where = ".".join(str(x) for x in err["loc"]) or "payload"
        parts.append(f"{where}: {err['msg']}")
    return "; ".join(parts)


def decode(model: type[Message], payload: bytes | str | None) -> Any:
    """Parse ``payload`` (JSON) as ``model``; empty means ``{}``. Raises :class:`ProtocolError`."""
    raw: Any
    if payload is None or (isinstance(payload, bytes | str) and not payload.strip()):
        raw = {}
    else:
        try:
            raw = json.loads(payload, parse_constant=_reject_constant)
        except (ValueError, UnicodeDecodeError) as exc:
            raise ProtocolError(f"not JSON: {exc}") from None
    if not isinstance(raw, dict):
        raise ProtocolError(f"expected a JSON object with fields {_fields(model)}")
    try:
        # JSON mode: strict about types, while enums are read from their string values
        return model.model_validate_json(json.dumps(raw))
    except ValidationError as exc:
        raise ProtocolError(f"{describe_validation(exc)} (valid fields: {_fields(model)})") from None


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def _fields(model: type[Message]) -> str:
    names = list(model.model_fields)
    return ", ".join(names) if names else "none"


def finite(values: list[float]) -> bool:
    return all(math.isfinite(v) for v in values)


# ------------------------------------------------------------------------ HTTP request bodies
class PivotSetpoint(Message):
    """``PUT /api/robots/{id}/pivot``: a pivot target about the registered RCM."""

    yaw_rad: Finite
    pitch_rad: Finite
    depth_m: Finite
    roll_rad: Finite = 0.0

    def as_list(self) -> list[float]:
        return [self.yaw_rad, self.pitch_rad, self.depth_m, self.roll_rad]


class PivotNudge(Message):
    """``POST /api/robots/{id}/pivot/nudge``: move the pivot target by these amounts."""

    d_yaw_rad: Finite = Field(default=0.0, ge=-0.2, le=0.2)
    d_pitch_rad: Finite = Field(default=0.0, ge=-0.2, le=0.2)
    d_depth_m: Finite = Field(default=0.0, ge=-0.02, le=0.02)
    d_roll_rad: Finite = Field(default=0.0, ge=-0.2, le=0.2)

    def as_list(self) -> list[float]:
        return [self.d_yaw_rad, self.d_pitch_rad, self.d_depth_m, self.d_roll_rad]


class LeaseRequest(Message):
    """``POST /api/robots/{id}/lease``: take control; ``takeover`` takes it from another holder."""

    takeover: bool = False


# ----------------------------------------------------------------------- HTTP response bodies
class LeaseInfo(Message):
    holder: str | None
    """Who holds control (a token's name), or null."""
    via: Literal["api", "browser"] | None = None
    since_s: Finite | None = None
    """Seconds since it was taken."""
    expires_in_s: Finite | None = None
    """An API lease lapses after this long without a command from its holder."""


class RobotSummary(Message):
    id: str
    online: bool
    io: Literal["sim", "device", "replay"] | None
    instrument: Instrument | None
    state: State | None
    mode: Mode | None
    lease: LeaseInfo
    operator_url: str
    monitor_url: str


class RobotStateView(Message):
    """``GET /api/robots/{id}/state`` and each message of its stream."""

    id: str
    online: bool
    age_s: Finite | None
    """Seconds since the robot's operating state was last heard (null: never)."""
    operating_state: OperatingState | None
    arm_js: list[Finite] | None
    forceps_js: list[Finite] | None
    tool_position_m: list[Finite] | None
    rcm_m: list[Finite] | None
    pivot_measured: list[Finite] | None
    pivot_setpoint: list[Finite] | None
    rcm_error_m: Finite | None
    tip_force_n: list[Finite] | None
    grasp_force_n: Finite | None
    grasp_torque_nm: Finite | None
    displayed_torque_nm: Finite | None = None
    """The torque the master handle displays: beta x the estimate (seed 001 eq. (22))."""
    true_tip_force_n: list[Finite] | None
    """The simulation's true jig force, when simulated."""
    lease: LeaseInfo
    console_target: list[Finite] | None
    """The pivot target the console streams, [yaw, pitch, depth, roll]."""


class CommandResult(Message):
    ok: bool
    command: str
    error: str | None = None
    state: OperatingState | None = None


class RecordingStatus(Message):
    """``/api/robots/{id}/recording``: whether the console records the robot, and where."""

    recording: bool
    path: str | None = None
    messages: int | None = None
    seconds: Finite | None = None


class ApiError(Message):
    detail: str


# ------------------------------------------------------------------------------------- replay
REPLAY_CONTROL = "replay/control"
REPLAY_STATUS = "replay/status"


class ReplayControl(Message):
    """``replay/control`` (a query to ``pneuma replay``): pause, play or seek; an empty query (action
    ``status``) only asks for the status. Replied with :class:`ReplayStatus`, or an error Reply."""

    action: Literal["pause", "play", "seek", "status"] = "status"
    t_s: Finite | None = Field(default=None, ge=0.0, description="Seek target, s from the recording's start.")
    speed: Finite | None = Field(default=None, ge=0.01, le=100.0, description="New playback speed.")

    @model_validator(mode="after")
    def _seek_has_target(self) -> ReplayControl:
        if self.action == "seek" and self.t_s is None:
            raise ValueError("seek needs t_s (s from the recording's start)")
        return self


class ReplayStatus(Message):
    """Where a replay is: replied to ``replay/control`` and published on ``replay/status``."""

    t_s: Finite
    """Playhead, s from the recording's start."""
    duration_s: Finite
    paused: bool
    speed: Finite
    file: str
    at_end: bool = False
    """Stopped at the last frame (without ``--loop``); play starts again from the beginning."""
    loop: bool = False
