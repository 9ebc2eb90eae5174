"""One self-contained HTML report of a recording (or of an experiment's run): no external assets, the
plots inline as base64 PNG (matplotlib, Agg). This module assembles the page; what goes in it comes from

- :mod:`.series`: the time series taken from a recording (paired by the robot's stamp),
- :mod:`.metrics`: every metric (:data:`METRICS`), beside the paper's figures (:data:`PAPER`),
- :mod:`.plots`: the plots, as inline PNG,
- :mod:`.html_page`: the page's HTML (style, tables, images, :func:`fmt`).

Their public names are importable from here too.

Times in a recording's report are seconds from the recording's start (log time), the ``t_s`` a replay
seeks to. Measured and setpoint (and estimated and true) messages are paired by the robot's ``stamp``
(the nearest one), so the recorder's receive jitter does not enter the errors. A metric whose data
is not in the recording is listed as ``n/a`` with the reason.
"""

from __future__ import annotations

import base64
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.recording.html_page import CSS, esc, fmt, img, page, table
from pneuma.robot.recording.metrics import (
    METRICS,
    PAPER,
    Metric,
    force_metrics,
    recording_metrics,
    topic_table,
)
from pneuma.robot.recording.plots import MAX_POINTS, plot_forces, plot_lines, plot_pressures, plot_tracking
from pneuma.robot.recording.reader import Recording, read_recording
from pneuma.robot.recording.series import F64, arm_tracking, force_pairs, pivot_tracking
from pneuma.robot.recording.writer import RECORDING_METADATA, SUMMARY_METADATA

if TYPE_CHECKING:
    from pneuma.robot.experiments.spec import Experiment, Outcome

__all__ = [
    "CSS",
    "F64",
    "MAX_POINTS",
    "MAX_ROWS",
    "METRICS",
    "PAPER",
    "Metric",
    "arm_tracking",
    "build_report",
    "experiment_report",
    "fmt",
    "force_metrics",
    "force_pairs",
    "pivot_tracking",
    "recording_metrics",
    "topic_table",
    "write_report",
]

MAX_ROWS = 500
"""Rows of the events and command tables (the rest are counted)."""


def _events_rows(rec: Recording, suffix: str, fields: Sequence[str]) -> tuple[list[list[Any]], int]:
    msgs = rec.get(suffix)
    rows = []
    for t, d in msgs[:MAX_ROWS]:
        rows.append([f"{(t - rec.start_ns) / 1e9:.3f}", *[d.get(f, "") for f in fields]])
    return rows, max(0, len(msgs) - MAX_ROWS)


def build_report(rec: Recording) -> str:
    """The HTML of a recording's report."""
    info = rec.info
    title = f"Pneuma recording {rec.path.name}"
    body = [f"<h1>{esc(title)}</h1>"]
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
    body += ["<h2>Recording</h2>", table(["", ""], head)]

    metrics = recording_metrics(rec)
    rows = []
    for met in metrics:
        value = esc(met.value) if met.value is not None else f'<span class="note">n/a: {esc(met.note)}</span>'
        if met.name == "missing_messages" and met.value:
            value = f'<span class="bad">{esc(met.value)}</span>'
        rows.append(
            [
                f"<code>{esc(met.name)}</code>",
                value,
                esc(met.paper) if met.paper is not None else "-",
                esc(met.paper_ref) or "-",
                esc(METRICS[met.name]),
            ]
        )
    body += [
        "<h2>Metrics</h2>",
        table(["metric", "Pneuma", "paper", "paper's source", "what"], rows, num=(1, 2)),
    ]

    topics = topic_table(rec)
    trows = [[f"<code>{esc(t)}</code>", n, f"{r:.1f}", miss, gaps or "-"] for t, n, r, miss, gaps in topics]
    body += [
        "<h2>Topics</h2>",
        table(["topic", "messages", "rate (Hz)", "missing", "gaps"], trows, num=(1, 2, 3)),
    ]
    if rec.malformed:
        body.append(f'<p class="bad">not JSON (kept raw): {esc(rec.malformed)}</p>')

    arm = arm_tracking(rec)
    names = info.arm_joint_names if info is not None else [f"q{i}" for i in range(6)]
    body.append("<h2>Joint tracking (arm)</h2>")
    body.append(
        img(
            None if arm is None else plot_tracking(arm[0], arm[1], arm[2], names, ["deg"] * 6, "arm joints"),
            "arm joints, measured against setpoint",
            "no arm/measured_js with arm/setpoint_js in the recording",
        )
    )
    piv = pivot_tracking(rec)
    body.append("<h2>Pivot tracking</h2>")
    if piv is None:
        body.append(img(None, "", "no pivot/measured_js with pivot/setpoint_js (the robot was not pivoting)"))
    else:
        t, m, s, rcm = piv
        body.append(
            img(
                plot_tracking(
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
            img(plot_lines([(t, rcm, "rcm_error")], "mm", "distance of the shaft from the RCM"), "rcm", "")
        )
    forces = force_pairs(rec)
    body.append("<h2>Forces</h2>")
    body.append(
        img(
            plot_forces(forces) if forces else None,
            "forces",
            "no forceps/measured_cf with sim/truth in the recording (true forces come only from simulation)",
        )
    )
    body.append("<h2>Chamber pressures</h2>")
    body.append(img(plot_pressures(rec), "pressures", "no pressures in the recording"))

    rows_c, more_c = _events_rows(rec, P.COMMAND_LOG, ["who", "verb", "ok", "reason"])
    body += [
        "<h2>Commands (command_log)</h2>",
        table(["t (s)", "who", "verb", "ok", "reason"], rows_c, num=(0,)),
    ]
    if more_c:
        body.append(f'<p class="note">and {more_c} more</p>')
    rows_e, more_e = _events_rows(rec, P.EVENTS, ["kind", "detail"])
    body += ["<h2>Events</h2>", table(["t (s)", "kind", "detail"], rows_e, num=(0,))]
    if more_e:
        body.append(f'<p class="note">and {more_e} more</p>')
    return page(title, body)


def write_report(recording: str | Path, out: str | Path) -> Path:
    """Read ``recording`` and write its report to ``out``."""
    rec = read_recording(recording)
    path = Path(out)
    path.write_text(build_report(rec), encoding="utf-8")
    return path


def experiment_report(exp: Experiment, params: Mapping[str, float], outcome: Outcome) -> str:
    """The HTML of one experiment's run: its metrics beside the paper's, its parameters, its plot."""
    title = f"Pneuma experiment {exp.name}"
    body = [f"<h1>{esc(title)}</h1>", f"<p>{esc(exp.summary)} ({esc(exp.seed_ref)})</p>"]
    rows = [
        [f"<code>{esc(k)}</code>", esc(v), esc(exp.paper[k]) if k in exp.paper else "-"]
        for k, v in outcome.metrics.items()
    ]
    body += ["<h2>Metrics</h2>", table(["metric", "Pneuma", "paper"], rows, num=(1, 2))]
    prow = [
        [f"<code>{esc(k)}</code>", esc(v), esc(exp.params[k].unit), esc(exp.params[k].help)]
        for k, v in params.items()
    ]
    body += ["<h2>Parameters</h2>", table(["parameter", "value", "unit", "meaning"], prow, num=(1,))]
    if outcome.series:
        from pneuma.robot.experiments.plot import plot_outcome

        with tempfile.TemporaryDirectory() as tmp:
            png = Path(tmp) / "plot.png"
            plot_outcome(exp, outcome, png)
            uri = "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
        body += ["<h2>Plot</h2>", img(uri, f"{exp.name} plot", "")]
    return page(title, body)
