"""The key table: which message travels on which key under ``pneuma/<id>/``, and what a commander
keeps of what a robot publishes.

A commander (the console, the Python client) keeps only what this table names, each message bounded
(:data:`MAX_PUBLISHED_BYTES`, :data:`~.decoding.MAX_JSON_DEPTH`) and validated before it is kept;
anything else under the robot's keys is dropped with a reason (:data:`DROP_REASONS`).
"""

from __future__ import annotations

from pneuma.robot.protocol import keys as K  # noqa: N812
from pneuma.robot.protocol import messages as M  # noqa: N812
from pneuma.robot.protocol.decoding import MAX_JSON_DEPTH, ProtocolError, bound_problem, decode
from pneuma.robot.protocol.replay import REPLAY_STATUS, ReplayStatus

TOPIC_MODELS: dict[str, type[M.Message]] = {
    K.OPERATING_STATE: M.OperatingState,
    K.ARM_MEASURED_JS: M.JointState,
    K.ARM_SETPOINT_JS: M.JointState,
    K.TOOL_MEASURED_CP: M.CartesianPose,
    K.RCM_MEASURED_CP: M.RcmState,
    K.PIVOT_MEASURED_JS: M.PivotState,
    K.PIVOT_SETPOINT_JS: M.PivotState,
    K.FORCEPS_MEASURED_JS: M.JointState,
    K.FORCEPS_MEASURED_CF: M.ForcepsWrench,
    K.GRASP_MEASURED_CF: M.GraspTorque,
    K.PRESSURES: M.Pressures,
    K.SIM_TRUTH: M.SimTruth,
    K.TIMING: M.Timing,
    K.EVENTS: M.Event,
    K.COMMAND_LOG: M.CommandLog,
    K.INFO: M.RobotInfo,
    K.PIVOT_SERVO_JP: M.ServoPivot,
    REPLAY_STATUS: ReplayStatus,
}
"""Key suffix (after ``pneuma/<id>/``) -> the message it carries."""

TO_ROBOT = frozenset({K.PIVOT_SERVO_JP})
"""Keys put to the robot (a commander hears its own stream, and another's, on them)."""

PUBLISHED: dict[str, type[M.Message]] = {
    k: m for k, m in TOPIC_MODELS.items() if k not in TO_ROBOT and k != K.INFO
}
"""What a robot (or ``pneuma replay``) puts: the keys a commander keeps, one latest message each.
``info`` is a queryable, answered on request (:data:`MAX_INFO_BYTES`)."""

MAX_PUBLISHED_BYTES = 64 * 1024
"""The longest published message a commander reads. The largest legitimate ones are an ``event`` or
a ``command_log`` naming a refused payload (the robot reads at most 4 kB of one, about 8 kB once
escaped in JSON); the states are under 1 kB. A longer one is dropped unread."""
MAX_INFO_BYTES = 512 * 1024
"""The longest ``info`` reply a commander reads: the URDF is about 6 kB, the calibration files a
few kB each; 512 kB is room for meshes-free URDFs of larger arms."""

DROP_REASONS = ("unknown_key", "too_large", "too_deep", "invalid")
"""Why a commander drops a message: a key the table does not name; longer than its bound; nested
deeper than :data:`~.decoding.MAX_JSON_DEPTH`; not its key's message (wrong fields, types, NaN)."""


class DroppedError(ProtocolError):
    """A message a commander does not keep, with the reason (one of :data:`DROP_REASONS`)."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


def decode_published(suffix: str, payload: bytes, max_bytes: int = MAX_PUBLISHED_BYTES) -> M.Message:
    """The message on ``pneuma/<id>/<suffix>``, bounded then validated. Raises :class:`DroppedError`."""
    model = PUBLISHED.get(suffix) if suffix != K.INFO else M.RobotInfo
    if model is None:
        known = ", ".join(sorted(PUBLISHED))
        raise DroppedError("unknown_key", f"{suffix[:80]!r} is not a published key (keys: {known})")
    problem = bound_problem(payload, max_bytes, MAX_JSON_DEPTH, "a commander")
    if problem is not None:
        raise DroppedError(problem[0], f"{suffix}: {problem[1]}")
    try:
        msg: M.Message = decode(model, payload)
    except ProtocolError as exc:
        raise DroppedError("invalid", f"{suffix}: {exc}") from None
    return msg
