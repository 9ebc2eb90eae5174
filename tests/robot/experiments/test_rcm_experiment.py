"""rcm-detect end to end (at its ``fast`` settings, noise and mismatch on): the RCM found
automatically (seed 002 section 5) lands within the issue's 2 mm of the simulated trocar."""

from __future__ import annotations

import pytest
from _runner import run_fast


@pytest.mark.slow
def test_auto_registered_rcm_is_within_2_mm_of_the_trocar() -> None:
    """Two hand-guided cones of 10 deg about the trocar: the robot registers the fitted fulcrum,
    2 mm or less from the trocar, with a reported uncertainty within its bound that covers the
    error; before any guiding the same request was refused for want of lines."""
    m = run_fast("rcm-detect")
    assert m["registered"], m["refusal"]
    assert m["rcm_detect_error_mm"] <= 2.0, m
    assert m["rcm_detect_std_mm"] <= 2.0
    assert m["rcm_detect_error_mm"] <= 3.0 * m["rcm_detect_std_mm"]
    assert "only 0 shaft lines" in m["refused_before_guiding"]
    assert m["tilt_rms_deg"] > 5.0
