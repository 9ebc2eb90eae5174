"""Shared helpers of the parameter modules."""

from __future__ import annotations

import math

_DEG = math.pi / 180.0


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(v * _DEG for v in values)
