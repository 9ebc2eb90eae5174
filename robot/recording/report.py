"""One self-contained HTML report of a recording (or of an experiment's run): no external assets, the
plots inline as base64 PNG (matplotlib, Agg).

Times in a recording's report are seconds from the recording's start (log time), the ``t_s`` a replay
seeks to. Measured and setpoint (and estimated and true) messages are paired by the robot's ``stamp``
(the nearest one), so the recorder's receive jitter does not enter the errors. A metric whose data
is not in the recording is listed as ``n/a`` with the reason.
"""

from __future__ import annotations

import base64
import html
import io
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.recording.reader import Recording, read_recording
from pneuma.robot.recording.writer import RECORDING_METADATA, SUMMARY_METADATA

if TYPE_CHECKING:
    from pneuma.robot.experiments.spec import Experiment, Outcome

F64 = NDArray[np.float64]
MAX_ROWS = 500
"""Rows of the events and command tables (the rest are counted)."""
MAX_POINTS = 6000
"""Points per plotted line (longer series are thinned evenly)."""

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


# ------------------------------------------------------------------------------------ series
def _t0(rec: Recording) -> int:
    return rec.start_ns


def _times(rec: Recording, msgs: Sequence[tuple[int, dict[str, Any]]]) -> F64:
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
    return _times(rec, a)[ia], [a[i] for i in ia], [b[i] for i in ib]


def _state_at(rec: Recording, t_s: F64) -> tuple[NDArray[np.str_], NDArray[np.str_]]:
    """The operating state and mode in force at each time (the latest published before it)."""
    ops = rec.get(P.OPERATING_STATE)
    if not ops:
        return np.full(len(t_s), ""), np.full(len(t_s), "")
    ot = _times(rec, ops)
    i = np.clip(np.searchsorted(ot, t_s, side="right") - 1, 0, len(ops) - 1)
    states = np.array([d.get("state", "") for _, d in ops])
    modes = np.array([d.get("mode", "") for _, d in ops])
    return states[i], modes[i]


# ----------------------------------------------------------------------------------- metrics
def _na(name: str, why: str) -> Metric:
    return Metric(name, None, why)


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


# ------------------------------------------------------------------------------------- plots
def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    _pyplot().close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _thin(*arrays: F64) -> list[F64]:
    n = len(arrays[0])
    step = max(1, math.ceil(n / MAX_POINTS))
    return [a[::step] for a in arrays]


def _plot_tracking(t: F64, m: F64, s: F64, names: Sequence[str], units: Sequence[str], title: str) -> str:
    plt = _pyplot()
    n = m.shape[1]
    cols = 2 if n > 3 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(10, 1.9 * rows + 0.8), dpi=90, sharex=True, squeeze=False)
    tt, mm, ss = _thin(t, m, s)
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= n:
            ax.axis("off")
            continue
        ax.plot(tt, ss[:, i], label="setpoint", linewidth=1.0, color="tab:orange")
        ax.plot(tt, mm[:, i], label="measured", linewidth=1.0, color="tab:blue")
        ax.set_ylabel(f"{names[i]} ({units[i]})")
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(loc="best", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t (s from the recording's start)")
    fig.suptitle(title)
    fig.tight_layout()
    return _png(fig)


def _plot_lines(series: Sequence[tuple[F64, F64, str]], ylabel: str, title: str) -> str:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(12 if len(series) > 6 else 10, 3.8), dpi=90)
    if len(series) > 10:
        ax.set_prop_cycle(color=plt.get_cmap("tab20").colors)
    for t, y, label in series:
        tt, yy = _thin(t, y)
        ax.plot(tt, yy, label=label, linewidth=1.0)
    ax.set_xlabel("t (s from the recording's start)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if len(series) > 6:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, ncol=2 if len(series) > 14 else 1)
    else:
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return _png(fig)


def _plot_forces(forces: dict[str, tuple[F64, F64, F64]]) -> str:
    plt = _pyplot()
    fig, axes = plt.subplots(len(forces), 1, figsize=(10, 2.2 * len(forces) + 0.6), dpi=90, sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (axis, (t, est, true)) in zip(axes, forces.items(), strict=True):
        tt, ee, rr = _thin(t, est, true)
        ax.plot(tt, rr, label="true (sim/truth)", linewidth=1.0, color="tab:orange")
        ax.plot(tt, ee, label="estimated (forceps/measured_cf)", linewidth=1.0, color="tab:blue")
        ax.set_ylabel(f"{axis} (N)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s from the recording's start)")
    fig.suptitle("forces: estimated against true")
    fig.tight_layout()
    return _png(fig)


def _plot_pressures(rec: Recording) -> str | None:
    msgs = rec.get(P.PRESSURES)
    if not msgs:
        return None
    t = _times(rec, msgs)
    names = msgs[0][1].get("names", [])
    series = []
    for j, name in enumerate(names):
        for c, chamber in enumerate("ab"):
            vals = [
                d["gauge_pa"][j][c] if j < len(d["gauge_pa"]) and c < len(d["gauge_pa"][j]) else math.nan
                for _, d in msgs
            ]
            if not all(math.isnan(v) for v in vals):
                series.append((t, np.array(vals) / 1e3, f"{name} {chamber}"))
    return _plot_lines(series, "gauge pressure (kPa)", "chamber pressures")


# -------------------------------------------------------------------------------------- HTML
CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ddd; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.bad { color: #b00; font-weight: bold; } .note { color: #777; } img { max-width: 100%; }
"""


def fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {fmt(x)}" for k, x in v.items())
    return str(v)


def _e(v: Any) -> str:
    return html.escape(v if isinstance(v, str) else fmt(v))


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], num: Sequence[int] = ()) -> str:
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        cells = []
        for i, v in enumerate(r):
            raw = v if isinstance(v, str) and v.startswith("<") else _e(v)
            cells.append(f'<td class="num">{raw}</td>' if i in num else f"<td>{raw}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _img(uri: str | None, alt: str, missing: str) -> str:
    if uri is None:
        return f'<p class="note">{_e(missing)}</p>'
    return f'<img src="{uri}" alt="{_e(alt)}">'


def _page(title: str, body: list[str]) -> str:
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title><style>{CSS}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )


def _events_rows(rec: Recording, suffix: str, fields: Sequence[str]) -> tuple[list[list[Any]], int]:
    msgs = rec.get(suffix)
    rows = []
    for t, d in msgs[:MAX_ROWS]:
        rows.append([f"{(t - _t0(rec)) / 1e9:.3f}", *[d.get(f, "") for f in fields]])
    return rows, max(0, len(msgs) - MAX_ROWS)


def build_report(rec: Recording) -> str:
    """The HTML of a recording's report."""
    info = rec.info
    title = f"Pneuma recording {rec.path.name}"
    body = [f"<h1>{_e(title)}</h1>"]
    meta = rec.metadata.get(RECORDING_METADATA, {})
    head: list[tuple[str, Any]] = [
        ("file", str(rec.path)),
        ("duration", f"{rec.duration_s:.3f} s"),
        ("messages", rec.messages),
        ("started (UTC)", meta.get("started_utc", "n/a")),
        ("recorded on", meta.get("host", "n/a")),
        ("complete", "yes" if rec.complete else "NO: no MCAP summary (the recorder did not stop cleanly)"),
    ]
    if SUMMARY_METADATA in rec.metadata:
        done = rec.metadata[SUMMARY_METADATA]
        head.append(("recorder's longest lag", f"{done.get('max_lag_ms', 'n/a')} ms"))
        head.append(("missing when recorded", done.get("missing", "n/a")))
    if info is not None:
        lim = info.pivot_limits
        head += [
            ("robot", info.robot_id),
            ("io", info.io),
            ("instrument", info.instrument.value),
            ("control rate", f"{info.rate_hz:g} Hz"),
            ("publish rate", f"{info.publish_hz:g} Hz"),
            ("haptic gain max", info.haptic_gain_max),
            ("servo timeout", f"{1e3 * info.servo_timeout_s:g} ms"),
            ("default RCM (m)", info.default_rcm_m),
            (
                "pivot limits",
                f"yaw {fmt(lim.yaw_rad)} rad, pitch {fmt(lim.pitch_rad)} rad, depth {fmt(lim.depth_m)} m, "
                f"roll {fmt(lim.roll_rad)} rad, cone half angle {fmt(lim.cone_half_angle_rad)} rad",
            ),
        ]
    else:
        head.append(("robot", f"{rec.robot_id} (no robot info in the recording)"))
    body += ["<h2>Recording</h2>", _table(["", ""], head)]

    metrics = recording_metrics(rec)
    rows = []
    for met in metrics:
        value = _e(met.value) if met.value is not None else f'<span class="note">n/a: {_e(met.note)}</span>'
        if met.name == "missing_messages" and met.value:
            value = f'<span class="bad">{_e(met.value)}</span>'
        rows.append(
            [
                f"<code>{_e(met.name)}</code>",
                value,
                _e(met.paper) if met.paper is not None else "-",
                _e(met.paper_ref) or "-",
                _e(METRICS[met.name]),
            ]
        )
    body += [
        "<h2>Metrics</h2>",
        _table(["metric", "Pneuma", "paper", "paper's source", "what"], rows, num=(1, 2)),
    ]

    topics = topic_table(rec)
    trows = [[f"<code>{_e(t)}</code>", n, f"{r:.1f}", miss, gaps or "-"] for t, n, r, miss, gaps in topics]
    body += [
        "<h2>Topics</h2>",
        _table(["topic", "messages", "rate (Hz)", "missing", "gaps"], trows, num=(1, 2, 3)),
    ]
    if rec.malformed:
        body.append(f'<p class="bad">not JSON (kept raw): {_e(rec.malformed)}</p>')

    arm = arm_tracking(rec)
    names = info.arm_joint_names if info is not None else [f"q{i}" for i in range(6)]
    body.append("<h2>Joint tracking (arm)</h2>")
    body.append(
        _img(
            None if arm is None else _plot_tracking(arm[0], arm[1], arm[2], names, ["deg"] * 6, "arm joints"),
            "arm joints, measured against setpoint",
            "no arm/measured_js with arm/setpoint_js in the recording",
        )
    )
    piv = pivot_tracking(rec)
    body.append("<h2>Pivot tracking</h2>")
    if piv is None:
        body.append(
            _img(None, "", "no pivot/measured_js with pivot/setpoint_js (the robot was not pivoting)")
        )
    else:
        t, m, s, rcm = piv
        body.append(
            _img(
                _plot_tracking(
                    t,
                    m,
                    s,
                    ["yaw", "pitch", "depth", "roll"],
                    ["deg", "deg", "mm", "deg"],
                    "pivot about the RCM",
                ),
                "pivot",
                "",
            )
        )
        body.append(
            _img(_plot_lines([(t, rcm, "rcm_error")], "mm", "distance of the shaft from the RCM"), "rcm", "")
        )
    forces = force_pairs(rec)
    body.append("<h2>Forces</h2>")
    body.append(
        _img(
            _plot_forces(forces) if forces else None,
            "forces",
            "no forceps/measured_cf with sim/truth in the recording (true forces come only from simulation)",
        )
    )
    body.append("<h2>Chamber pressures</h2>")
    body.append(_img(_plot_pressures(rec), "pressures", "no pressures in the recording"))

    rows_c, more_c = _events_rows(rec, P.COMMAND_LOG, ["who", "verb", "ok", "reason"])
    body += [
        "<h2>Commands (command_log)</h2>",
        _table(["t (s)", "who", "verb", "ok", "reason"], rows_c, num=(0,)),
    ]
    if more_c:
        body.append(f'<p class="note">and {more_c} more</p>')
    rows_e, more_e = _events_rows(rec, P.EVENTS, ["kind", "detail"])
    body += ["<h2>Events</h2>", _table(["t (s)", "kind", "detail"], rows_e, num=(0,))]
    if more_e:
        body.append(f'<p class="note">and {more_e} more</p>')
    return _page(title, body)


def write_report(recording: str | Path, out: str | Path) -> Path:
    """Read ``recording`` and write its report to ``out``."""
    rec = read_recording(recording)
    path = Path(out)
    path.write_text(build_report(rec), encoding="utf-8")
    return path


# ------------------------------------------------------------------------------- experiments
def experiment_report(exp: Experiment, params: Mapping[str, float], outcome: Outcome) -> str:
    """The HTML of one experiment's run: its metrics beside the paper's, its parameters, its plot."""
    title = f"Pneuma experiment {exp.name}"
    body = [f"<h1>{_e(title)}</h1>", f"<p>{_e(exp.summary)} ({_e(exp.seed_ref)})</p>"]
    rows = [
        [f"<code>{_e(k)}</code>", _e(v), _e(exp.paper[k]) if k in exp.paper else "-"]
        for k, v in outcome.metrics.items()
    ]
    body += ["<h2>Metrics</h2>", _table(["metric", "Pneuma", "paper"], rows, num=(1, 2))]
    prow = [
        [f"<code>{_e(k)}</code>", _e(v), _e(exp.params[k].unit), _e(exp.params[k].help)]
        for k, v in params.items()
    ]
    body += ["<h2>Parameters</h2>", _table(["parameter", "value", "unit", "meaning"], prow, num=(1,))]
    if outcome.series:
        from pneuma.robot.experiments.plot import plot_outcome

        with tempfile.TemporaryDirectory() as tmp:
            png = Path(tmp) / "plot.png"
            plot_outcome(exp, outcome, png)
            uri = "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
        body += ["<h2>Plot</h2>", _img(uri, f"{exp.name} plot", "")]
    return _page(title, body)
