"""Setpoint limiting shared by the controllers: motion toward a goal within speed and acceleration
limits, clamping into joint ranges, and the bound on one jump of a streamed setpoint."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control import kernels as K  # noqa: N812  (as the controllers read it)

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Checked:
    """A streamed setpoint after its limits: the value to use (None: refused), what the limits
    changed (``note``, empty: nothing) and why it was refused (``refusal``, empty: accepted)."""

    value: F64 | None
    note: str = ""
    refusal: str = ""


def limit_motion(
    q: F64, qd: F64, goal: F64, v_max: F64, a_max: F64, dt: float, goal_qd: F64 | None = None
) -> tuple[F64, F64]:
    """One tick from (q, qd) toward ``goal``, which moves at ``goal_qd`` (default: still): speed
    within ``v_max``, acceleration within ``a_max``, closing on the goal no faster than lets it stop
    there. The goal's own velocity is fed forward, so a goal moving within the limits (the pivot
    servo's joint goal) is followed without lag; the closing motion scales all joints together, so
    toward a still goal the path is the straight line in joint space."""
    c = np.ascontiguousarray
    q, qd, goal, v_max, a_max = c(q, float), c(qd, float), c(goal, float), c(v_max, float), c(a_max, float)
    gv = np.zeros(q.shape[0]) if goal_qd is None else c(goal_qd, float)
    q_new, v = np.empty(q.shape[0]), np.empty(q.shape[0])
    # per tick, twice (the pivot servo's goal, the arm's setpoint): compiled, element by element
    K.limit_motion(q, qd, goal, v_max, a_max, float(dt), gv, q_new, v)
    return q_new, v


def as_setpoint(value: object, n: int, what: str) -> F64:
    """``value`` as ``n`` finite floats, or ValueError saying what was wrong."""
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {n} numbers, got {value!r}") from None
    if a.shape != (n,):
        raise ValueError(f"{what} must be {n} numbers, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be finite, got {a.tolist()}")
    return a


def clamp_joints(
    q: F64, lo: Sequence[float], hi: Sequence[float], names: Sequence[str], degrees: bool = True
) -> tuple[F64, str]:
    """``q`` clamped into [lo, hi] per joint, and a note naming each joint clamped with its range
    (empty when nothing was clamped). Angles are quoted in degrees, else in mm."""
    lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    out = np.clip(q, lo_a, hi_a)
    if np.array_equal(out, q):
        return out, ""
    scale, unit = (math.degrees(1.0), "deg") if degrees else (1e3, "mm")
    notes = [
        f"{name} {v * scale:.1f} {unit} clamped to [{a * scale:.1f}, {b * scale:.1f}] {unit}"
        for name, v, a, b, c in zip(names, q, lo_a, hi_a, out, strict=True)
        if v != c
    ]
    return out, "; ".join(notes)


def jump_refusal(q: F64, previous: F64, max_jump: float, names: Sequence[str], degrees: bool = True) -> str:
    """Why a streamed setpoint ``q`` is refused as one jump from ``previous`` larger than
    ``max_jump`` on some joint; empty when it is not."""
    jump = np.abs(q - previous)
    if float(np.max(jump)) <= max_jump:
        return ""
    scale, unit = (math.degrees(1.0), "deg") if degrees else (1e3, "mm")
    j = int(np.argmax(jump))
    return (
        f"{names[j]} would jump {jump[j] * scale:.1f} {unit} in one setpoint; at most "
        f"{max_jump * scale:.1f} {unit} (stream a path, or move there first)"
    )
