"""Reading a payload as a message: strict, and every problem said with what would be valid."""

from __future__ import annotations

import json
import math
from typing import Any

from pneuma.robot.protocol.messages import Message
from pydantic import ValidationError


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
