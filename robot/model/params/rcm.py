"""Parameters of the automatic RCM detection: the fulcrum fitted to the shaft lines a hand-guided
tool sweeps about its trocar (seed 002 section 5 names it as the next step after 2.3's registration
at the tool tip)."""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import SEED_ARM, param
from pneuma.robot.model.params._common import _DEG


@dataclass(frozen=True)
class RcmDetectParams:
    """What the robot samples while hand-guided, and when it refuses the fitted fulcrum."""

    sample_rate_hz: float = param(
        50.0,
        "shaft lines sampled at 50 Hz while hand-guided: a hand tilts a tool below 2 Hz, so 25 "
        "samples a tilt period at the fastest; one forward kinematics each (tens of us) costs the "
        "1 kHz loop nothing",
    )
    buffer_s: float = param(
        30.0,
        "the newest 30 s of lines are kept (1500 at 50 Hz, 36 kB): a few cones about the trocar "
        "take 10-20 s, and lines older than that may come from before the tool was inserted",
    )
    min_lines_1: int = param(
        50, "at least 1 s of guiding (50 lines): fewer give no residual to judge the fit by"
    )
    min_tilt_rad: float = param(
        4.0 * _DEG,
        "the shaft directions must spread at least 4 deg rms about their mean: along the shaft the "
        "fulcrum is seen only through the tilt (the normal matrix's smallest eigenvalue is the lines' "
        "mean sin^2 of tilt); at 4 deg the encoders' 0.2 mm of tip noise maps to ~3 mm along the shaft "
        "per line, averaged down by the lines",
    )
    max_std_m: float = param(
        2.0e-3,
        "the fit's largest standard deviation (any direction) at most 2 mm: the RCM error the pivot "
        f"servo ({SEED_ARM} eq. (14)-(17)) may add to at most 2 mm before it strains the abdominal "
        "wall; a tip registered by eye at the trocar (2.3) is not better",
    )
    max_residual_rms_m: float = param(
        4.0e-3,
        "the lines' rms distance from the fitted point at most 4 mm: the abdominal wall (300 N/m) "
        "lets the shaft off its trocar by 1-3 mm under a guiding hand; more means the lines do not "
        "share one fulcrum (the tool was not inserted, or was moved to another trocar)",
    )
