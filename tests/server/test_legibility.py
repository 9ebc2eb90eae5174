"""Force arrows that stay legible at both scales (server/legibility.py): the force's length at 5 cm per
newton, never shorter than 15 mm once there is a force to show, and none for noise."""

from __future__ import annotations

import numpy as np
import pytest
from pneuma.server.legibility import ARROW_MIN_FORCE_N, ARROW_MIN_M, arrow_points
from pneuma.server.scene import FORCE_SCALE_M_PER_N

P = np.array([0.1, 0.7, -0.1])


@pytest.mark.parametrize(
    ("force_n", "length_m"),
    [(1.0, 0.05), (2.0, 0.10), (0.1, ARROW_MIN_M), (0.5 * ARROW_MIN_FORCE_N, 0.0), (0.0, 0.0)],
)
def test_an_arrow_is_the_force_but_never_too_short_to_see(force_n: float, length_m: float) -> None:
    direction = np.array([0.6, 0.0, -0.8])
    seg = arrow_points(P, force_n * direction, FORCE_SCALE_M_PER_N)
    assert seg.shape == (1, 2, 3) and np.allclose(seg[0, 0], P)
    drawn = seg[0, 1] - seg[0, 0]
    assert float(np.linalg.norm(drawn)) == pytest.approx(length_m, abs=1e-6)
    if length_m > 0:
        np.testing.assert_allclose(drawn / np.linalg.norm(drawn), direction, atol=1e-6)
