"""Robot ids, the keys every message travels on, and the encoding tag of each message."""

from __future__ import annotations

PREFIX = "pneuma"
SCHEMA_VERSION = 2
"""2: the commander's authenticator on commands and servo_jp; timing as LoopTiming."""
AUTH_SCHEME = "pneuma-hmac-sha256/1"
"""How commands and setpoints are authenticated (:mod:`.auth`); what ``info`` names."""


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
