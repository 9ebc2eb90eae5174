"""Reading a payload as a message: strict, and every problem said with what would be valid.

Parsing is pydantic's own (jiter, in Rust): no Python recursion, so JSON nested however deep is an
error, never a ``RecursionError``. What the robot takes from the network (:func:`decode_inbound`) is
bounded before it is parsed: at most ``MAX_INBOUND_BYTES``, nested at most ``MAX_JSON_DEPTH`` deep.
"""

from __future__ import annotations

import math
import re
from typing import Any

from pneuma.robot.protocol.messages import Message
from pydantic import ValidationError

MAX_INBOUND_BYTES = 4096
"""The longest payload the robot parses. The largest legitimate one, a ``servo_jp`` (or a
``forceps`` or ``hand_guide_force`` command) with 17-digit numbers and a seq of 2^53, is under 150
bytes; 4 kB leaves room for indented JSON. A larger one is dropped unread, with an event."""
MAX_JSON_DEPTH = 8
"""The deepest nesting the robot parses: its messages nest 2 deep (an object holding a list)."""

_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_NOT_BRACKET = re.compile(rb"[^\[\]{}]")


class ProtocolError(ValueError):
    """A payload that does not fit its message: says what was wrong and what is valid."""


def describe_validation(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors():
        where = ".".join(str(x) for x in err["loc"]) or "payload"
        msg = err["msg"]
        if err["type"] == "finite_number":
            msg = f"{_number(err['input'])} is not a finite number"
        parts.append(f"{where}: {msg}")
    return "; ".join(parts)


def _number(x: Any) -> str:
    if isinstance(x, float) and math.isnan(x):
        return "NaN"
    if isinstance(x, float) and math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    return repr(x)


def decode(model: type[Message], payload: bytes | str | None) -> Any:
    """Parse ``payload`` (JSON) as ``model``; empty means ``{}``. Raises :class:`ProtocolError`."""
    if payload is None or not payload.strip():
        payload = b"{}"
    try:
        # JSON mode: strict about types, while enums are read from their string values
        return model.model_validate_json(payload)
    except ValidationError as exc:
        errors = exc.errors()
        first = errors[0] if errors else None
        if first is not None and first["type"] == "json_invalid":
            raise ProtocolError(f"not JSON: {first['msg'].removeprefix('Invalid JSON: ')}") from None
        if first is not None and first["type"] == "model_type" and not first["loc"]:
            raise ProtocolError(f"expected a JSON object with fields {_fields(model)}") from None
        raise ProtocolError(f"{describe_validation(exc)} (valid fields: {_fields(model)})") from None


def inbound_problem(payload: bytes) -> str | None:
    """Why the robot must not parse ``payload`` (too long, or nested too deep), or None."""
    if len(payload) > MAX_INBOUND_BYTES:
        return f"{len(payload)} bytes, more than the {MAX_INBOUND_BYTES} the robot reads"
    if payload.count(b"[") + payload.count(b"{") <= MAX_JSON_DEPTH:
        return None  # cannot nest deeper than it has brackets: the common case, at C speed
    depth = deepest = 0
    for c in _NOT_BRACKET.sub(b"", _STRING.sub(b"", payload)):
        depth += 1 if c in b"[{" else -1
        deepest = max(deepest, depth)
    if deepest > MAX_JSON_DEPTH:
        return f"JSON nested {deepest} deep, more than the {MAX_JSON_DEPTH} the robot reads"
    return None


def decode_inbound(model: type[Message], payload: bytes | None) -> Any:
    """:func:`decode` for what the robot takes from the network, bounded first (:func:`inbound_problem`)."""
    if payload is not None:
        problem = inbound_problem(payload)
        if problem is not None:
            raise ProtocolError(problem)
    return decode(model, payload)


def _fields(model: type[Message]) -> str:
    names = list(model.model_fields)
    return ", ".join(names) if names else "none"


def finite(values: list[float]) -> bool:
    return all(math.isfinite(v) for v in values)
