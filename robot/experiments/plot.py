"""PNG plots of an experiment's time series (matplotlib, imported only here)."""

from __future__ import annotations

from pathlib import Path

from pneuma.robot.experiments.spec import Experiment, Outcome


def plot_outcome(exp: Experiment, outcome: Outcome, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = dict(outcome.series)
    x_key = next((k for k in series if k.startswith("t_")), None)
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    x = series.pop(x_key) if x_key else None
    for name, values in series.items():
        if not isinstance(values, list) or not values:
            continue
        if x is not None and len(values) == len(x):
            ax.plot(x, values, label=name, linewidth=1.0)
        else:
            ax.plot(values, label=name, marker="o", linewidth=1.0)
    ax.set_xlabel(x_key or "index")
    ax.set_title(f"{exp.name} ({exp.seed_ref})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
