"""The seed 000 experiments run end to end (at reduced duration) with noise and mismatch on.

The thresholds are the levels the current controllers reach in simulation; where that already meets
the paper's figure, the paper's figure is the threshold (seed 000 4.1-4.2).
"""

from __future__ import annotations

import math

import pytest
from _runner import run_fast
from pneuma.robot.errors import ParameterError
from pneuma.robot.experiments.registry import EXPERIMENTS

_run = run_fast


def test_tracking_meets_the_papers_mean_errors() -> None:
    """q1 and q2 follow the 60 deg sinusoids (0.4 and 0.5 Hz) with mean errors below the paper's
    0.87 and 0.59 deg, and the reversals' peaks (static friction) below its 2 deg."""
    m = _run("forceps-tracking")
    assert m["mae_q1_deg"] < 0.87
    assert m["mae_q2_deg"] < 0.59
    assert m["max_err_q1_deg"] < 2.0
    assert m["max_err_q2_deg"] < 2.0
    assert all(math.isfinite(float(v)) for v in m.values())


@pytest.mark.parametrize("name", ["force-z", "force-y", "force-grasp"])
def test_force_observer_errors_stay_a_fraction_of_the_force(name: str) -> None:
    """The sensorless estimate follows the jig's force sensor: max error / max force below the
    paper's 20 %."""
    m = _run(name)
    assert m["max_force_n"] > 1.0, "the jig was actually pressed"
    assert m["error_ratio"] < 0.2
    assert m["mean_error_n"] < 0.4
    assert m["setpoints_limited"] == 0, "the seed's references are inside the robot's setpoint limits"


def test_a_reference_past_the_robots_limits_is_clamped_and_counted() -> None:
    """A 40 deg grasp sinusoid from 20 deg open asks the opening for -20 deg; the robot's forceps
    stream clamps it at 10 deg past closed, and the run counts the ticks it did."""
    m = _run("force-grasp", amplitude_deg=40.0, periods=0.5, identify=0)
    assert m["setpoints_limited"] > 100
    assert m["max_force_n"] > 1.0


def test_steps_report_their_increments() -> None:
    """The staircase reports one settled increment per step and the worst steady error."""
    m = _run("forceps-steps")
    assert len(m["increments_deg"]) == EXPERIMENTS["forceps-steps"].fast["steps"]
    assert isinstance(m["resolved"], bool)
    assert m["steady_error_max_deg"] < 5.0


def test_unknown_or_out_of_range_parameters_are_refused_with_the_valid_ones() -> None:
    exp = EXPERIMENTS["force-z"]
    with pytest.raises(ParameterError, match=r"valid: .*amplitude_deg in"):
        exp.resolve({"bogus": "1"})
    with pytest.raises(ParameterError, match=r"freq_hz in \[0.05, 2\]"):
        exp.resolve({"freq_hz": "100"})
    with pytest.raises(ParameterError, match="not a number"):
        exp.resolve({"freq_hz": "fast"})
    with pytest.raises(ParameterError, match="out of range"):
        exp.resolve({"freq_hz": "nan"})
    with pytest.raises(ParameterError, match="integer"):
        EXPERIMENTS["forceps-steps"].resolve({"joint": "1.5"})
