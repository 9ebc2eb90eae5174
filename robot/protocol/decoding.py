"""Reading a payload as a message: strict, and every problem said with what would be valid.

Parsing is pydantic's own (jiter, in Rust): no Python recursion, so JSON nested however deep is an
error, never a ``RecursionError``. What the robot takes from the network (:func:`decode_inbound`) is
bounded before it is parsed: at most ``MAX_INBOUND_BYTES``, nested at most ``MAX_JSON_DEPTH`` deep.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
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
    problem = bound_problem(payload, MAX_INBOUND_BYTES, MAX_JSON_DEPTH, "the robot")
    return None if problem is None else problem[1]


def bound_problem(payload: bytes, max_bytes: int, max_depth: int, reader: str) -> tuple[str, str] | None:
    """(``too_large`` or ``too_deep``, why) when ``payload`` is longer than ``max_bytes`` or nested
    deeper than ``max_depth``; None when ``reader`` may parse it."""
    if len(payload) > max_bytes:
        return "too_large", f"{len(payload)} bytes, more than the {max_bytes} {reader} reads"
    if payload.count(b"[") + payload.count(b"{") <= max_depth:
        return None  # cannot nest deeper than it has brackets: the common case, at C speed
    brackets = np.frombuffer(_NOT_BRACKET.sub(b"", _STRING.sub(b"", payload)), dtype=np.uint8)
    opens = (brackets == ord("[")) | (brackets == ord("{"))
    deepest = int(np.cumsum(np.where(opens, 1, -1)).max()) if brackets.size else 0
    if deepest > max_depth:
        return "too_deep", f"JSON nested {deepest} deep, more than the {max_depth} {reader} reads"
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
