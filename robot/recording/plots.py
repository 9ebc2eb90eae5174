"""The plots of a report, each a PNG (matplotlib, Agg) returned as a ``data:`` URI to inline: tracking
(measured against setpoint, one panel per joint), lines, forces (estimated against true) and the
chamber pressures. Times are seconds from the recording's start.
"""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.recording.reader import Recording
from pneuma.robot.recording.series import F64, log_times

MAX_POINTS = 6000
"""Points per plotted line (longer series are thinned evenly)."""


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


def plot_tracking(t: F64, m: F64, s: F64, names: Sequence[str], units: Sequence[str], title: str) -> str:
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


def plot_lines(series: Sequence[tuple[F64, F64, str]], ylabel: str, title: str) -> str:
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


def plot_forces(forces: dict[str, tuple[F64, F64, F64]]) -> str:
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


def plot_pressures(rec: Recording) -> str | None:
    msgs = rec.get(P.PRESSURES)
    if not msgs:
        return None
    t = log_times(rec, msgs)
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
    return plot_lines(series, "gauge pressure (kPa)", "chamber pressures")
