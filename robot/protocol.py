"""Every message that crosses Zenoh, and every key it travels on: the robot's wire contract.

JSON payloads in SI units (radians, metres, newtons, seconds), each tagged with a Zenoh encoding
``application/json;pneuma.<message>/<version>``. What the robot publishes carries ``seq`` (a
monotonic sequence number per key) and ``stamp`` (seconds, the robot's clock); a setpoint stream sent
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
pneuma/<id>/pivot/servo_jp         -> robot   ServoPivot (a stream)
pneuma/<id>/cmd/<verb>             queryable  see COMMANDS; replies Reply
pneuma/<id>/commanders/<name>      liveliness a commander's presence (console, script)
=================================  =========  ==============================================
"""

from __future__ import annotations

import json
import math
from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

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
    stamp: Finite = Field(description="Robot clock, s.")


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
    io: Literal["sim", "device"]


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
    frame: str = "tool_tip"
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
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ProtocolError(f"{describe_validation(exc)} (valid fields: {_fields(model)})") from None


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def _fields(model: type[Message]) -> str:
    names = list(model.model_fields)
    return ", ".join(names) if names else "none"


def finite(values: list[float]) -> bool:
    return all(math.isfinite(v) for v in values)
