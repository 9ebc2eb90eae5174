"""The metrics of a recording's report: :data:`METRICS` (every one, with what it is), the paper's
figure set beside some of them (:data:`PAPER`), :func:`recording_metrics` and the per-topic table. A
metric whose data is not in the recording is a :class:`Metric` without a value and with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.recording.reader import Recording
from pneuma.robot.recording.series import F64, arm_tracking, force_pairs, pivot_tracking

METRICS: dict[str, str] = {
    "duration_s": "length of the recording, s",
    "messages": "messages recorded (every topic)",
    "message_rate_hz": "messages per second (every topic)",
    "missing_messages": "seq numbers never received, over every topic (gaps)",
    "arm_max_tracking_err_deg": "arm joints: max |measured - setpoint| while ENABLED, deg (worst joint)",
    "arm_mean_tracking_err_deg": "arm joints: mean |measured - setpoint| while ENABLED, deg (all joints)",
    "pivot_max_err_yaw_deg": "pivot yaw (psi): max |measured - setpoint|, deg",
    "pivot_max_err_pitch_deg": "pivot pitch (theta): max |measured - setpoint|, deg",
    "pivot_max_err_depth_mm": "pivot depth: max |measured - setpoint|, mm",
    "pivot_max_err_roll_deg": "pivot roll: max |measured - setpoint|, deg",
    "rcm_error_max_mm": "max distance of the shaft from the RCM (pivot/measured_js rcm_error_m), mm",
    "force_z_max_error_n": "tip force z: max |estimated - true|, N",
    "force_z_mean_error_n": "tip force z: mean |estimated - true|, N",
    "force_z_max_force_n": "tip force z: max |true|, N",
    "force_z_error_ratio": "tip force z: max error / max force",
    "force_y_max_error_n": "tip force y: max |estimated - true|, N",
    "force_y_mean_error_n": "tip force y: mean |estimated - true|, N",
    "force_y_max_force_n": "tip force y: max |true|, N",
    "force_y_error_ratio": "tip force y: max error / max force",
    "grasp_max_error_n": "grasp force: max |estimated - true|, N",
    "grasp_mean_error_n": "grasp force: mean |estimated - true|, N",
    "grasp_max_force_n": "grasp force: max |true|, N",
    "grasp_error_ratio": "grasp force: max error / max force",
    "commands": "commands the robot received (command_log)",
    "commands_refused": "commands it refused",
    "events": "events it published",
    "missed_deadlines": "control deadlines missed during the recording (timing)",
    "p99_lateness_ms": "control loop p99 lateness, worst window (timing), ms",
}
"""Every metric of a recording's report, with what it is."""

PAPER: dict[str, tuple[str, str]] = {
    "pivot_max_err_yaw_deg": ("pivot", "max_err_psi_deg"),
    "pivot_max_err_pitch_deg": ("pivot", "max_err_theta_deg"),
    "rcm_error_max_mm": ("pivot", "rcm_error_max_mm"),
    "force_z_max_error_n": ("force-z", "max_error_n"),
    "force_z_mean_error_n": ("force-z", "mean_error_n"),
    "force_z_error_ratio": ("force-z", "error_ratio"),
    "force_y_max_error_n": ("force-y", "max_error_n"),
    "force_y_mean_error_n": ("force-y", "mean_error_n"),
    "force_y_error_ratio": ("force-y", "error_ratio"),
    "grasp_max_error_n": ("force-grasp", "max_error_n"),
    "grasp_mean_error_n": ("force-grasp", "mean_error_n"),
    "grasp_error_ratio": ("force-grasp", "error_ratio"),
}
"""A report metric -> (experiment, its metric) whose paper figure it is set beside (where the paper
gives one: ``pneuma experiment``'s ``paper`` values, robot.experiments.registry)."""


@dataclass(frozen=True)
class Metric:
    name: str
    value: Any
    """A number, or None when the recording lacks the data (``note`` says why)."""
    note: str = ""
    paper: Any = None
    paper_ref: str = ""


def _na(name: str, why: str) -> Metric:
    return Metric(name, None, why)


def force_metrics(estimated: F64, true: F64) -> dict[str, float]:
    """As the force experiments define them (robot.experiments.forceps): max and mean |error|, max
    |true| and the error ratio, max error / max force (infinite without a force)."""
    err = np.abs(np.asarray(estimated) - np.asarray(true))
    max_force = float(np.max(np.abs(true)))
    return {
        "max_error_n": float(err.max()),
        "mean_error_n": float(err.mean()),
        "max_force_n": max_force,
        "error_ratio": float(err.max() / max_force) if max_force > 0 else math.inf,
    }


def recording_metrics(rec: Recording) -> list[Metric]:
    """Every metric of :data:`METRICS`, in that order, with the paper's figure where there is one."""
    out: dict[str, Metric] = {}
    dur = rec.duration_s
    out["duration_s"] = Metric("duration_s", dur)
    out["messages"] = Metric("messages", rec.messages)
    out["message_rate_hz"] = Metric("message_rate_hz", rec.messages / dur if dur > 0 else None)
    out["missing_messages"] = Metric("missing_messages", rec.missing())

    arm = arm_tracking(rec)
    if arm is None:
        for n in ("arm_max_tracking_err_deg", "arm_mean_tracking_err_deg"):
            out[n] = _na(n, "no arm/measured_js and arm/setpoint_js")
    else:
        _, m, s, en = arm
        if not en.any():
            for n in ("arm_max_tracking_err_deg", "arm_mean_tracking_err_deg"):
                out[n] = _na(n, "the robot was never ENABLED")
        else:
            err = np.abs(m[en] - s[en])
            out["arm_max_tracking_err_deg"] = Metric("arm_max_tracking_err_deg", float(np.nanmax(err)))
            out["arm_mean_tracking_err_deg"] = Metric("arm_mean_tracking_err_deg", float(np.nanmean(err)))

    piv = pivot_tracking(rec)
    names = (
        "pivot_max_err_yaw_deg",
        "pivot_max_err_pitch_deg",
        "pivot_max_err_depth_mm",
        "pivot_max_err_roll_deg",
    )
    if piv is None:
        for n in (*names, "rcm_error_max_mm"):
            out[n] = _na(n, "no pivot/measured_js with pivot/setpoint_js (never in pivot mode)")
    else:
        _, m, s, rcm = piv
        err = np.nanmax(np.abs(m - s), axis=0)
        for i, n in enumerate(names):
            out[n] = Metric(n, float(err[i]))
        out["rcm_error_max_mm"] = Metric("rcm_error_max_mm", float(np.nanmax(rcm)))

    forces = force_pairs(rec)
    for axis, prefix in (("z", "force_z"), ("y", "force_y"), ("grasp", "grasp")):
        keys = ("max_error_n", "mean_error_n", "max_force_n", "error_ratio")
        if axis not in forces:
            for k in keys:
                out[f"{prefix}_{k}"] = _na(
                    f"{prefix}_{k}", "no forceps/measured_cf with sim/truth (not simulated?)"
                )
            continue
        fm = force_metrics(forces[axis][1], forces[axis][2])
        for k in keys:
            n = f"{prefix}_{k}"
            if k == "error_ratio" and not math.isfinite(fm[k]):
                out[n] = _na(n, "no true force in the recording (no contact)")
            else:
                out[n] = Metric(n, fm[k])

    log = [d for _, d in rec.get(P.COMMAND_LOG)]
    out["commands"] = Metric("commands", len(log))
    out["commands_refused"] = Metric("commands_refused", sum(1 for d in log if not d.get("ok")))
    out["events"] = Metric("events", len(rec.get(P.EVENTS)))
    timing = [d for _, d in rec.get(P.TIMING)]
    if len(timing) >= 2:
        missed = int(timing[-1].get("missed_deadlines", 0)) - int(timing[0].get("missed_deadlines", 0))
        out["missed_deadlines"] = Metric("missed_deadlines", missed)
    else:
        out["missed_deadlines"] = _na("missed_deadlines", "fewer than two timing messages")
    if timing:
        # lateness_p99_s since schema 2; p99_lateness_s in recordings made before
        worst = max(float(d.get("lateness_p99_s", d.get("p99_lateness_s", 0.0))) for d in timing)
        out["p99_lateness_ms"] = Metric("p99_lateness_ms", 1e3 * worst)
    else:
        out["p99_lateness_ms"] = _na("p99_lateness_ms", "no timing messages")
    return [_with_paper(out[n]) for n in METRICS]


def _with_paper(m: Metric) -> Metric:
    if m.name not in PAPER:
        return m
    from pneuma.robot.experiments.registry import EXPERIMENTS

    exp_name, key = PAPER[m.name]
    exp = EXPERIMENTS.get(exp_name)
    if exp is None or key not in exp.paper:
        return m
    return Metric(m.name, m.value, m.note, exp.paper[key], f"{exp.seed_ref} ({exp.name}: {key})")


def topic_table(rec: Recording) -> list[tuple[str, int, float, int, str]]:
    """(topic, messages, rate Hz, missing, gaps in words) per topic."""
    dur = rec.duration_s
    tracks = rec.seq_tracks()
    rows = []
    for topic in sorted(rec.topics):
        tr = tracks[topic]
        rows.append((topic, tr.count, tr.count / dur if dur > 0 else 0.0, tr.missing, tr.describe_gaps()))
    return rows
