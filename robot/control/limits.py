"""Setpoint limiting shared by the controllers: motion toward a goal within speed and acceleration
limits, clamping into joint ranges, and the bound on one jump of a streamed setpoint."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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
    gv = np.zeros_like(q) if goal_qd is None else goal_qd
    delta = goal - q
    e = delta - gv * dt  # what is left once the goal's own motion of this tick is followed
    v_close = e / dt
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v_stop = np.sqrt(2.0 * a_max * np.abs(e))
        ratio = np.where(np.abs(v_close) > 0, v_stop / np.abs(v_close), np.inf)
    v_des = gv + v_close * min(1.0, float(np.min(ratio)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio_v = np.where(np.abs(v_des) > 0, v_max / np.abs(v_des), np.inf)
    v_des = v_des * min(1.0, float(np.min(ratio_v)))
    dv = v_des - qd
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio_a = np.where(np.abs(dv) > 0, a_max * dt / np.abs(dv), np.inf)
    v = qd + dv * min(1.0, float(np.min(ratio_a)))
    q_new = q + v * dt
    # never pass the goal (the step that would lands on it, at the goal's speed)
    passed = (np.sign(goal - q_new) != np.sign(delta)) & (delta != 0)
    return np.where(passed, goal, q_new), np.where(passed, gv, v)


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
