"""Parameters of the virtual RCM and its allowed motion (seed 002 section 2.3)."""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import SEED_ARM, param
from pneuma.robot.model.params._common import _DEG, _deg


@dataclass(frozen=True)
class PivotParams:
    """The virtual RCM (seed 002 section 2.3, eq. (14)-(17)) and its allowed motion."""

    nominal_joints_rad: tuple[float, ...] = param(
        _deg(0, -60, 30, 0, -30, 0),
        "not given: upper arm lowered 60 deg, forearm raised 30 deg, wrist pitched down so the shaft is "
        f"horizontal along +y, the zero pivot of {SEED_ARM} eq. (33)-(35)",
    )
    nominal_depth_m: float = param(0.10, "not given: 100 mm of the shaft inside the trocar")
    yaw_range_rad: tuple[float, ...] = param(
        _deg(-30, 30), f"not given: twice the 15 deg of {SEED_ARM} eq. (33)"
    )
    pitch_range_rad: tuple[float, ...] = param(
        _deg(-18, 18),
        "not given: the arm's reach below the trocar, with the wrist pitch kept off "
        "its slider crank's dead points, bounds pitch to +/-18 deg (15 deg in seed 002 eq. (33))",
    )
    depth_range_m: tuple[float, ...] = param(
        (0.045, 0.18),
        "45 mm minimum from the RCM, as the dVRK requires before Cartesian motion; "
        "180 mm maximum insertion, within the arm's reach at every pivot in the cone",
    )
    withdrawn_depth_m: float = param(
        0.0,
        "the shallowest depth setpoint: the tip back at the RCM, where it was registered (a pose the "
        "operator saw the tool in); above it the tip would go where nobody checked. Between here and "
        "the minimum of depth_range_m only the insertion moves",
    )
    roll_range_rad: tuple[float, ...] = param(_deg(-90, 90), "not given: J5 range with margin")
    cone_half_angle_rad: float = param(
        30 * _DEG,
        "not given: the shaft's angle from the nominal axis: twice the 15 deg of seed 002 eq. (33), and "
        "every pose within it and the box reachable from the default RCM (checked over 3000 samples)",
    )
