"""Which message travels on which key, and the JSON Schema an MCAP file carries for it.

A channel's schema is named after its message type, ``pneuma.<message>/<version>`` with the message in
snake case (``pneuma.joint_state/1`` serves ``arm/measured_js``, ``arm/setpoint_js`` and
``forceps/measured_js``), encoding ``jsonschema``, data the pydantic model's JSON Schema. A key this
table does not know is recorded without a schema (MCAP schema id 0): nothing is dropped for being new.
"""

from __future__ import annotations

import functools
import json
import re

from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

TOPIC_MODELS = P.TOPIC_MODELS
"""Key suffix (after ``pneuma/<id>/``) -> the message it carries (the wire schema's table)."""

ONE_SHOT = frozenset({P.EVENTS, P.COMMAND_LOG, P.INFO})
"""Keys whose messages happen once (not a state that is sent again and again)."""

INBOUND = P.TO_ROBOT
"""Keys the robot subscribes to: recorded, never replayed (a replay must not drive a robot)."""


def split_topic(topic: str) -> tuple[str, str] | None:
    """``pneuma/<id>/<suffix>`` -> (id, suffix); None for a topic outside ``pneuma/``."""
    parts = topic.split("/", 2)
    if len(parts) != 3 or parts[0] != P.PREFIX or not parts[1] or not parts[2]:
        return None
    return parts[1], parts[2]


def model_for(topic: str) -> type[P.Message] | None:
    split = split_topic(topic)
    return None if split is None else TOPIC_MODELS.get(split[1])


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def schema_name(model: type[P.Message]) -> str:
    """``JointState`` -> ``pneuma.joint_state/1``."""
    return P.encoding_name(_snake(model.__name__))


@functools.cache
def schema_data(model: type[P.Message]) -> bytes:
    """The model's JSON Schema (pydantic's), as UTF-8 JSON."""
    return json.dumps(model.model_json_schema(), sort_keys=True).encode()


def zenoh_encoding(suffix: str) -> str:
    """The encoding the robot tags a key with: ``application/json;pneuma.arm.measured_js/1``."""
    if suffix == P.INFO:
        return "application/json;" + P.encoding_name("robot_info")
    return "application/json;" + P.encoding_name(suffix.replace("/", "."))
