"""The console's HTTP API (``pneuma server``): its request and response bodies."""

from __future__ import annotations

from typing import Literal

from pneuma.robot.protocol.messages import (
    Finite,
    Instrument,
    LatencyStats,
    Message,
    Mode,
    OperatingState,
    State,
    Timing,
)
from pydantic import Field

MADE_MS_DOC = (
    "When the operator made this input, wall clock in ms since the Unix epoch (a page's "
    "performance.timeOrigin + performance.now()); optional. Refused (422) unless within the console's "
    "clock window (server/latency.py: at most 0.5 s ahead of its clock, at most 5 s behind it). The "
    "robot times the target it makes to when it takes it (input-to-applied latency)."
)


# ------------------------------------------------------------------------ HTTP request bodies
class PivotSetpoint(Message):
    """``PUT /api/robots/{id}/pivot``: a pivot target about the registered RCM."""

    yaw_rad: Finite
    pitch_rad: Finite
    depth_m: Finite
    roll_rad: Finite = 0.0
    made_ms: Finite | None = Field(default=None, gt=0.0, description=MADE_MS_DOC)

    def as_list(self) -> list[float]:
        return [self.yaw_rad, self.pitch_rad, self.depth_m, self.roll_rad]


class PivotNudge(Message):
    """``POST /api/robots/{id}/pivot/nudge``: move the pivot target by these amounts."""

    d_yaw_rad: Finite = Field(default=0.0, ge=-0.2, le=0.2)
    d_pitch_rad: Finite = Field(default=0.0, ge=-0.2, le=0.2)
    d_depth_m: Finite = Field(default=0.0, ge=-0.02, le=0.02)
    d_roll_rad: Finite = Field(default=0.0, ge=-0.2, le=0.2)
    made_ms: Finite | None = Field(default=None, gt=0.0, description=MADE_MS_DOC)

    def as_list(self) -> list[float]:
        return [self.d_yaw_rad, self.d_pitch_rad, self.d_depth_m, self.d_roll_rad]


RATE_DT_MAX_S = 0.1
"""A rate command moves the target for at most this long: a page polling its pad at 50 Hz sends one
every 20 ms, and a stalled request is never made up for with a long step."""


class PivotRate(Message):
    """``POST /api/robots/{id}/pivot/rate`` (and the operator page's ``rate``, gamepad.js): move the
    pivot target at these rates for ``dt_s``. Each rate must be within the robot's pivot speed limits
    (refused with 422 past them); the console adds ``rate x dt_s`` as a nudge."""

    yaw_rad_s: Finite = 0.0
    pitch_rad_s: Finite = 0.0
    depth_m_s: Finite = 0.0
    roll_rad_s: Finite = 0.0
    dt_s: Finite = Field(gt=0.0, le=RATE_DT_MAX_S)
    made_ms: Finite | None = Field(default=None, gt=0.0, description=MADE_MS_DOC)

    def as_list(self) -> list[float]:
        return [self.yaw_rad_s, self.pitch_rad_s, self.depth_m_s, self.roll_rad_s]


class EndoscopePose(Message):
    """``PUT /api/robots/{id}/endoscope``: where the simulated endoscope is and the point it looks at,
    in ``base`` (m), and its vertical field of view (rad; null: the default). Refused (422) with the
    valid range when the scope is too far from the RCM, looks at a point too close or too far, looks
    within 10 deg of the vertical, or has a field outside its range (robot/model/params/endoscope.py)."""

    position_m: list[Finite] = Field(min_length=3, max_length=3)
    look_at_m: list[Finite] = Field(min_length=3, max_length=3)
    fov_rad: Finite | None = None


class EndoscopeState(Message):
    """``GET /api/robots/{id}/endoscope``: the simulated endoscope's pose, in ``base``."""

    position_m: list[Finite]
    look_at_m: list[Finite]
    fov_rad: Finite
    direction: list[Finite] = Field(description="The unit view direction.")
    default: bool = Field(
        description="The default pose beside the RCM (it follows the RCM when one is registered); "
        "false once an operator has set one."
    )
    rcm_m: list[Finite] = Field(
        description="The RCM the pose is checked against: the registered one, else the robot's default."
    )
    set_by: str | None = Field(default=None, description="Who set it (null: the default).")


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
    age_s: Finite | None = None
    """Seconds since the robot's operating state was last heard (null: never): its freshness."""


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
    """``/api/robots/{id}/recording``: whether the console records the robot (or what it recorded
    last), who started it, and why the last one stopped."""

    recording: bool
    name: str | None = Field(default=None, description="The recording's file name.")
    path: str | None = Field(
        default=None, description="Where the console keeps it; shown to operators only, not monitors."
    )
    started_by: str | None = None
    stopped_because: str | None = Field(
        default=None, description="Why the last recording stopped: who stopped it, or the cap it reached."
    )
    messages: int | None = None
    seconds: Finite | None = None
    bytes: int | None = None


class RobotStats(Message):
    """One robot in ``GET /api/stats``: how the console keeps up with it, and what it dropped."""

    scene_frames: int | None = Field(description="Scene updates sent (null: no viewer).")
    plot_frames: int | None = Field(description="Plot updates sent (null: no viewer).")
    pages: int | None = Field(description="Pages open on its viewer (null: no viewer).")
    stream_max_gap_s: Finite = Field(description="Largest gap between consecutive pivot messages, s.")
    robot_timing: Timing | None = Field(description="The robot's newest loop timing.")
    input_to_applied: LatencyStats | None = Field(
        default=None,
        description="Pivot inputs that carried made_ms: made (browser or client wall clock) to taken by "
        "the robot for its next tick, over the last 10 s, as the robot measured them (null: none).",
    )
    robot_to_scene: LatencyStats | None = Field(
        default=None,
        description="Age of the robot state the scene drew, when it drew it (robot stamp mapped to "
        "wall clock by the robot's timing.wall_ns), over the last 10 s (null: no viewer or no stamps).",
    )
    latency_warning: str = Field(default="", description="Why a latency is past 100 ms ('' if none).")
    dropped: dict[str, int] = Field(
        description="Messages under pneuma/<id>/ dropped, per reason: too_large, too_deep (bytes or "
        "JSON nesting over the bound, unread), invalid (not its key's message); unknown_key stays 0 "
        "(the console hears only the wire schema's key table). The operating state, events and command "
        "log are counted as they arrive, the other keys as they are read."
    )
    last_drop: str = Field(description="The reason and key of the last message dropped ('' if none).")


class ZenohStats(Message):
    """What the console refused from Zenoh before any robot was listed."""

    robots_listed: int = Field(description="Robots with a liveliness token and a valid info.")
    robots_pending: int = Field(description="Announced by a liveliness token, without a valid info yet.")
    max_robots: int = Field(description="The most robot ids the console follows at once.")
    refused: dict[str, int] = Field(
        description="Liveliness announcements refused, per reason: too_many_robots (over max_robots), "
        "bad_id (not a robot id), no_info (no valid info reply, not listed)."
    )


class ConsoleStats(Message):
    """``GET /api/stats``."""

    robots: dict[str, RobotStats]
    zenoh: ZenohStats


class ApiError(Message):
    detail: str
