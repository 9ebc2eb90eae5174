"""The seed 001 experiments run end to end (at their ``fast`` settings) with noise and mismatch on.

Where the simulation reaches the paper's figure the paper's figure is the threshold, with the
margin the paper's own scatter allows (seed 001 7.1-7.3, section 6).
"""

from __future__ import annotations

import math

import pytest
from _runner import run_fast
from pneuma.robot.control import stability

_run = run_fast


def test_free_motion_estimate_is_better_with_the_viscosity_term() -> None:
    """Fig. 10-11: with nothing in the jaws, eq. (21) reads near zero (paper 3 mN m RMS, here
    below 4.5) and clearly better than without its viscosity term (paper 6 mN m)."""
    m = _run("grasp-free")
    assert m["rmse_compensated_mnm"] < 4.5
    assert m["rmse_compensated_mnm"] < 0.75 * m["rmse_uncompensated_mnm"]


def test_static_grasp_error_is_within_the_papers_7_mnm() -> None:
    """Fig. 13: the torque staircase 10-80 mN m is estimated within the paper's 7 mN m."""
    m = _run("grasp-static")
    assert m["max_error_mnm"] < 7.0
    assert 0.0 < m["rmse_mnm"] <= m["max_error_mnm"]


def test_grasp_error_grows_with_the_opening() -> None:
    """Fig. 14: the 56 mN m grasp at five openings; the error at 10 deg is smaller than at 50 deg."""
    m = _run("grasp-angle")
    rmse = m["rmse_by_angle_mnm"]
    assert m["angles_deg"] == [10.0, 20.0, 30.0, 40.0, 50.0]
    assert len(rmse) == 5
    assert all(math.isfinite(r) and r > 0.0 for r in rmse)
    assert rmse[0] < rmse[-1]
    assert m["max_error_mnm"] < 7.0


def test_bilateral_grasp_displays_beta_times_the_estimate() -> None:
    """Fig. 15: squeezing the master grasps the sensor; the handle shows beta = 12 times the
    estimated torque (within 20 %), and the estimate follows the sensor (paper 6 mN m RMS)."""
    m = _run("grasp-bilateral")
    assert m["max_torque_mnm"] > 10.0, "the jaws actually grasped"
    assert m["display_ratio"] == pytest.approx(12.0, rel=0.2)
    assert m["rmse_estimation_mnm"] < 6.0


def test_haptic_stability_reports_the_linear_limit_and_a_settled_loop_below_it() -> None:
    """Section 6: beta_max is the (finite) limit of the full linear model, and the simulated loop at
    0.9 beta_max settles."""
    m = _run("haptic-stability")
    assert math.isfinite(m["beta_max"])
    assert m["beta_max"] > 0.0
    assert m["beta_max"] == pytest.approx(stability.beta_limit(model="full"), rel=1e-9)
    assert math.isfinite(m["beta_max_without_valve_and_line"])
    assert isinstance(m["stable_at_0_9"], bool)
    assert m["stable_at_0_9"] is True
    assert isinstance(m["unstable_at_1_1"], bool)
