"""Driving forces and torques from measured chamber pressures (nominal areas), and the valve's
voltage convention. Seed 000 3.4: f = A_a P_a - A_b P_b; seed 001 eq. (5) and (18)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.robot.model.params.pneumatics import Cylinder, VaneMotor

F64 = NDArray[np.float64]
CENTRE_V = NOMINAL.pneumatics.valve.centre_v
V_MIN, V_MAX = 0.0, 10.0


def areas(c: Cylinder) -> tuple[float, float]:
    """Cap-end and rod-end piston areas, m^2."""
    a = math.pi * c.bore_m**2 / 4.0
    return a, a - math.pi * c.rod_m**2 / 4.0


def arm_drive_effort(p_gauge: F64, params: RobotParams = NOMINAL) -> F64:
    """Measured driving effort of J0..J5: torque (N m) of the vanes, rod force (N) of the cylinders.

    ``p_gauge`` is (11, 2) or (6, 2) gauge pressures [a, b]; a pushes the positive direction.
    """
    out = np.zeros(6)
    pn = params.pneumatics.arm
    for i, act in enumerate((pn.J0, pn.J1, pn.J2, pn.J3, pn.J4, pn.J5)):
        pa, pb = p_gauge[i]
        if isinstance(act, VaneMotor):
            out[i] = act.displacement_m3_per_rad * (pa - pb)
        else:
            aa, ab = areas(act)
            out[i] = aa * pa - ab * pb
    return out


def forceps_cylinder_force(p_gauge: F64, params: RobotParams = NOMINAL) -> F64:
    """Rod forces of the three forceps cylinders (N), positive extending (phi increasing)."""
    aa, ab = areas(params.pneumatics.forceps.cylinder)
    return aa * p_gauge[6:9, 0] - ab * p_gauge[6:9, 1]


def grasper_closing_force(p_gauge: F64, params: RobotParams = NOMINAL) -> float:
    """Slave cylinder force along x_s, positive closing (rod pulled: the rod-end chamber)."""
    aa, ab = areas(params.pneumatics.grasper.slave)
    return float(ab * p_gauge[9, 1] - aa * p_gauge[9, 0])


def bellows_force(p_gauge: F64, params: RobotParams = NOMINAL) -> float:
    """Bellows force F_b (N), positive opening the handle: pressure times the bellows area."""
    d = params.grasper.master.bellows_diameter_m
    return float(math.pi * d * d / 4.0 * p_gauge[10, 0])


def to_volts(drive: F64 | float) -> F64:
    """Valve voltage for a signed drive (V about the 5 V centre; positive pressurises chamber a)."""
    return np.clip(CENTRE_V + np.asarray(drive, dtype=float), V_MIN, V_MAX)
