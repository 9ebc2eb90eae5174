"""Parameters of the simulated laparoscope (the endoscope view of the console). The seeds have no
camera: every value here is chosen, with the reason."""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import param
from pneuma.robot.model.params._common import _DEG


@dataclass(frozen=True)
class EndoscopeParams:
    """Where the simulated endoscope sits by default, and which poses it may be set to."""

    default_offset_m: tuple[float, ...] = param(
        (0.05, 0.0, 0.04),
        "not given: the scope's port 50 mm beside and 40 mm above the instrument's trocar (in base, "
        "from the RCM), as a laparoscope's port sits a hand's width from an instrument port, close "
        "enough that the picture's right is the instrument's right",
    )
    default_look_depth_m: float = param(
        0.12,
        "not given: the scope looks at the point 120 mm along the zero-pivot insertion axis, the tip "
        "of the tool at the nominal 100 mm with 20 mm of the jaws' working range beyond it; the scope "
        "then sits about 140 mm from what it looks at",
    )
    default_fov_rad: float = param(
        60 * _DEG,
        "not given: a 60 deg vertical field, the 70-80 deg diagonal of a laparoscope's picture",
    )
    fov_range_rad: tuple[float, ...] = param(
        (20 * _DEG, 100 * _DEG), "not given: from a zoomed 20 deg to a wide 100 deg field"
    )
    max_from_rcm_m: float = param(
        0.40,
        "not given: the scope's tip within 400 mm of the RCM (the arm's whole reach about it), so a "
        "typing slip (metres for millimetres) is refused, not a camera somewhere in the room",
    )
    look_distance_range_m: tuple[float, ...] = param(
        (0.02, 0.50),
        "not given: what it looks at 20 mm to 500 mm away (closer is a point without a direction, "
        "farther is beyond the arm's reach)",
    )
    min_from_vertical_rad: float = param(
        10 * _DEG,
        "not given: the view at least 10 deg from straight up or down: the picture's up is the "
        "world's +z projected into it, undefined along the vertical",
    )


ENDOSCOPE = EndoscopeParams()
