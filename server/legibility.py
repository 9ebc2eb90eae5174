"""What keeps the scene readable on a projector and at both of its scales: the overview (the arm about
0.9 m away) and the endoscope's picture (the tool tip about 0.14 m away), six times closer.

A projector washes out light greys on white: the grid's lines are drawn darker than viser's default
(its 200 and 140 grey), and the force arrows in saturated colours (server/scene.py). An arrow's
thickness is in metres, the same on every page: 5 mm thick with a 12 mm head it is 2-3 pixels and
its head 5-6 across in the overview at 640 pixels high, 20 and 45 in the endoscope's picture. Its
length is the force's (5 cm per newton) but at least ``ARROW_MIN_M``, so that a tenth of a newton
still shows its direction in the overview; the label beside the tip gives the values.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

GRID_CELL_COLOR = (150, 150, 150)
GRID_SECTION_COLOR = (70, 70, 70)
ARROW_SIZE = {"shaft_radius": 0.0025, "head_radius": 0.006, "head_length": 0.012}
"""viser's arrow sizes, m: 5 mm thick with a 12 mm head."""
ARROW_MIN_M = 0.015
"""A force is drawn at least 15 mm long (a 1 N force is 50 mm: the scale holds from 0.3 N up)."""
ARROW_MIN_FORCE_N = 0.02
"""Below this a force draws no length at all: the estimate's noise has no direction worth showing."""


def arrow_points(
    p_base_from: NDArray[np.float64], f_base_n: NDArray[np.float64], m_per_n: float
) -> NDArray[np.float32]:
    """The (1, 2, 3) segment viser's arrows take for force ``f`` drawn from ``p``: ``m_per_n`` per
    newton, at least :data:`ARROW_MIN_M` long for a force of :data:`ARROW_MIN_FORCE_N` or more."""
    p = np.asarray(p_base_from, dtype=np.float64)
    f = np.asarray(f_base_n, dtype=np.float64)
    n = float(np.linalg.norm(f))
    length = 0.0 if n < ARROW_MIN_FORCE_N else max(m_per_n * n, ARROW_MIN_M)
    end = p if length == 0.0 else p + (length / n) * f
    return np.array([[p, end]], dtype=np.float32)
