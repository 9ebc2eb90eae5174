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
    0.9 beta_max settles; under the master's passivity guard the loop at 1.1 and 2 times beta_max
    does not grow either."""
    m = _run("haptic-stability")
    assert math.isfinite(m["beta_max"])
    assert m["beta_max"] > 0.0
    assert m["beta_max"] == pytest.approx(stability.beta_limit(model="full"), rel=1e-9)
    assert math.isfinite(m["beta_max_without_valve_and_line"])
    assert isinstance(m["stable_at_0_9"], bool)
    assert m["stable_at_0_9"] is True
    assert isinstance(m["unstable_at_1_1"], bool)
    assert m["guarded_stable_at_1_1_and_2"] is True


def test_bilateral_grasp_holds_the_jig_without_a_limit_cycle() -> None:
    """At seed 001's beta = 12 on the sensor jig, the master's passivity guard keeps the 2 Hz limit
    cycle out: the true torque's 1-10 Hz ripple within 2 mN m and no lost contact (without the
    guard, as seed 001 has it: several mN m and the jaws let go), the handle still showing beta
    times the estimate within 10 %, the gain kept whole."""
    m = _run("grasp-bilateral")
    assert m["torque_ripple_mnm"] <= 2.0
    assert m["contact_lost_s"] == 0.0
    assert m["display_ratio"] == pytest.approx(12.0, rel=0.1)
    assert m["gain_share_min"] == 1.0
    assert m["dissipated_mj"] > 0.0, "the guard had work to do"
    from pneuma.robot.experiments.grasper import SETTLE_S, bilateral_run, holding_metrics

    raw = bilateral_run(12.0, math.radians(25.0), SETTLE_S + 3.0, lambda _: None, passivity=False)
    unguarded = holding_metrics(raw, raw["t_s"] > SETTLE_S + 0.5)
    assert unguarded["torque_ripple_mnm"] > 2.0 * m["torque_ripple_mnm"]
    assert unguarded["contact_lost_s"] > 0.1
