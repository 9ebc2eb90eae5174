"""Shared by the experiment tests: run an experiment at its ``fast`` settings."""

from __future__ import annotations

import itertools
from typing import Any

from pneuma.robot.experiments.registry import EXPERIMENTS


def run_fast(name: str, **overrides: float) -> dict[str, Any]:
    """Run ``name`` with its reduced settings (and ``overrides``); check the progress reports and
    return the metrics."""
    exp = EXPERIMENTS[name]
    sets = {k: str(v) for k, v in {**exp.fast, **overrides}.items()}
    fractions: list[float] = []
    outcome = exp.run(exp.resolve(sets), fractions.append)
    assert fractions[-1] == 1.0, "the progress reaches 100 %"
    assert all(b >= a for a, b in itertools.pairwise(fractions)), "progress is monotone"
    return outcome.metrics
