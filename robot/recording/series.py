"""The time series a report is made of, taken from a recording: log times (s from the recording's
start), robot stamps and vector fields of messages, measured and setpoint (estimated and true)
messages paired by the robot's ``stamp`` (the nearest one, so the recorder's receive jitter does not
enter the errors), the operating state in force at each time, and the arm, pivot and force series
the metrics and plots use.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.recording.reader import Recording

F64 = NDArray[np.float64]


def _t0(rec: Recording) -> int:
    return rec.start_ns


def log_times(rec: Recording, msgs: Sequence[tuple[int, dict[str, Any]]]) -> F64:
    return (np.array([t for t, _ in msgs], dtype=np.int64) - _t0(rec)) / 1e9


def _stamps(msgs: Sequence[tuple[int, dict[str, Any]]]) -> F64:
    return np.array([float(d.get("stamp", math.nan)) for _, d in msgs])


def _vectors(msgs: Sequence[tuple[int, dict[str, Any]]], field: str) -> F64:
    rows = [d.get(field) for _, d in msgs]
    width = max((len(r) for r in rows if isinstance(r, list)), default=0)
    out = np.full((len(rows), width), math.nan)
    for i, r in enumerate(rows):
        if isinstance(r, list) and r:
            out[i, : len(r)] = r
    return out


def _nearest(stamps_from: F64, stamps_to: F64) -> tuple[NDArray[np.intp], F64]:
    """For each of ``stamps_to``, the index of the nearest of ``stamps_from`` (sorted) and how far."""
    idx = np.clip(np.searchsorted(stamps_from, stamps_to), 1, max(len(stamps_from) - 1, 1))
    lo = idx - 1
    pick = np.where(np.abs(stamps_from[lo] - stamps_to) <= np.abs(stamps_from[idx] - stamps_to), lo, idx)
    return pick, np.abs(stamps_from[pick] - stamps_to)


def _paired(rec: Recording, a_suffix: str, b_suffix: str, max_dt_s: float = 0.05) -> tuple[Any, Any, Any]:
    """The messages of ``a`` with the message of ``b`` nearest in robot stamp (within ``max_dt_s``):
    (log times of a, a's messages, b's messages), or Nones."""
    a, b = rec.get(a_suffix), rec.get(b_suffix)
    if not a or not b:
        return None, None, None
    sb = _stamps(b)
    order = np.argsort(sb, kind="stable")
    pick, dt = _nearest(sb[order], _stamps(a))
    keep = dt <= max_dt_s
    ia = np.flatnonzero(keep)
    ib = order[pick[keep]]
    return log_times(rec, a)[ia], [a[i] for i in ia], [b[i] for i in ib]


def _state_at(rec: Recording, t_s: F64) -> tuple[NDArray[np.str_], NDArray[np.str_]]:
    """The operating state and mode in force at each time (the latest published before it)."""
    ops = rec.get(P.OPERATING_STATE)
    if not ops:
        return np.full(len(t_s), ""), np.full(len(t_s), "")
    ot = log_times(rec, ops)
    i = np.clip(np.searchsorted(ot, t_s, side="right") - 1, 0, len(ops) - 1)
    states = np.array([d.get("state", "") for _, d in ops])
    modes = np.array([d.get("mode", "") for _, d in ops])
    return states[i], modes[i]


def arm_tracking(rec: Recording) -> tuple[F64, F64, F64, NDArray[np.bool_]] | None:
    """(t, measured, setpoint, enabled mask), positions in deg; None without both streams."""
    t, meas, sp = _paired(rec, P.ARM_MEASURED_JS, P.ARM_SETPOINT_JS)
    if t is None or not len(t):
        return None
    m = np.degrees(_vectors(meas, "position"))
    s = np.degrees(_vectors(sp, "position"))
    states, _ = _state_at(rec, t)
    return t, m, s, states == P.State.ENABLED.value


def pivot_tracking(rec: Recording) -> tuple[F64, F64, F64, F64] | None:
    """(t, measured, setpoint, rcm error mm): [yaw deg, pitch deg, depth mm, roll deg]."""
    t, meas, sp = _paired(rec, P.PIVOT_MEASURED_JS, P.PIVOT_SETPOINT_JS)
    if t is None or not len(t):
        return None
    scale = np.array([180.0 / math.pi, 180.0 / math.pi, 1e3, 180.0 / math.pi])
    m = _vectors(meas, "position") * scale
    s = _vectors(sp, "position") * scale
    rcm = 1e3 * np.array([float(d.get("rcm_error_m", math.nan)) for _, d in meas])
    return t, m, s, rcm


def force_pairs(rec: Recording) -> dict[str, tuple[F64, F64, F64]]:
    """Per axis (``z``, ``y``, ``grasp``): (t, estimated N, true N), estimated as the force
    experiments take it (0 where eq. (8) is singular for the component)."""
    t, est, true = _paired(rec, P.FORCEPS_MEASURED_CF, P.SIM_TRUTH)
    if t is None or not len(t):
        return {}
    f = _vectors(est, "force")
    valid = _vectors(est, "force_valid")
    jig = _vectors(true, "jig_force")
    out: dict[str, tuple[F64, F64, F64]] = {}
    for axis, k in (("z", 2), ("y", 1)):
        if f.shape[1] > k and jig.shape[1] > k:
            e = np.where(valid[:, k] == 1.0, f[:, k], 0.0)
            out[axis] = (t, e, jig[:, k])
    ge = np.array([float(d.get("grasp_force", math.nan)) for _, d in est])
    gt = np.array([float(d.get("grasp_force", math.nan)) for _, d in true])
    out["grasp"] = (t, ge, gt)
    return out
