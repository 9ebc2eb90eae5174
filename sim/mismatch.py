"""The plant's true parameters: the nominal ones perturbed, reproducibly, by a seeded draw.

Only physical quantities a real robot would get wrong are perturbed: masses, inertias, friction,
springs, valve conductance, the chambers' dead volumes, the tubes' volumes and the seals' drag.
Geometry (link lengths) stays exact, as after a kinematic calibration.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from pneuma.robot.model.params import RobotParams
from pneuma.sim.world import Mismatch

PERTURBED = (
    "arm.masses.M1_kg",
    "arm.masses.M2_kg",
    "arm.instrument.m_kg",
    "arm.gravity_compensation.f_gs_n",
    "arm.gravity_compensation.k_s_n_per_m",
    "arm.yaw_inertia.I0z_kg_m2",
    "arm.yaw_inertia.I1y_kg_m2",
    "arm.yaw_inertia.I1z_kg_m2",
    "arm.yaw_inertia.I1yz_kg_m2",
    "arm.yaw_inertia.I2y_kg_m2",
    "arm.yaw_inertia.I2z_kg_m2",
    "arm.yaw_inertia.I2yz_kg_m2",
    "arm.yaw_inertia.B_nm_s_per_rad",
    "forceps.C1_nm_s_per_rad",
    "forceps.Cg_nm_s_per_rad",
    "forceps.D1_nm",
    "forceps.Dg_nm",
    "forceps.mu_1",
    "grasper.master.bellows_k_n_per_m",
    "pneumatics.arm.valve_conductance_m3_per_s_pa",
    "pneumatics.forceps.valve_conductance_m3_per_s_pa",
    "pneumatics.grasper.valve_conductance_m3_per_s_pa",
    "dynamics.arm.inertia_kg_m2",
    "dynamics.arm.coulomb_nm",
    "dynamics.arm.viscous_nm_s_per_rad",
    "dynamics.forceps.piston_mass_kg",
    "dynamics.grasper.slave_mass_kg",
    "dynamics.grasper.slave_viscosity_n_s_per_m",
    "dynamics.grasper.slave_coulomb_n",
    "dynamics.grasper.bellows_damping_n_s_per_m",
    # drawn after the above, so that their draws stay what they were
    "pneumatics.arm.J0.dead_volume_m3",
    "pneumatics.arm.J1.dead_volume_m3",
    "pneumatics.arm.J2.dead_volume_m3",
    "pneumatics.arm.J3.dead_volume_m3",
    "pneumatics.arm.J4.dead_volume_m3",
    "pneumatics.arm.J5.dead_volume_m3",
    "pneumatics.forceps.cylinder.dead_volume_m3",
    "pneumatics.forceps.cylinder.seal_viscous_n_s_per_m",
    "pneumatics.grasper.slave.dead_volume_m3",
    "pneumatics.grasper.bellows_dead_volume_m3",
    "pneumatics.arm.tube.inner_diameter_m",
    "pneumatics.forceps.tube.inner_diameter_m",
    "pneumatics.grasper.tube.inner_diameter_m",
)
"""A tube's bore is perturbed, not its length: its volume changes (as the square of the bore) and
its transport delay, which the length sets, stays the nominal one the controllers compensate."""


def _replace_path(obj: Any, path: list[str], fn: Any) -> Any:
    head, *rest = path
    value = getattr(obj, head)
    new = fn(value) if not rest else _replace_path(value, rest, fn)
    return dataclasses.replace(obj, **{head: new})


def perturb(nominal: RobotParams, mismatch: Mismatch) -> RobotParams:
    """The nominal parameters with each of :data:`PERTURBED` scaled by U(1 - s, 1 + s)."""
    if mismatch.scale < 0 or mismatch.scale >= 1:
        raise ValueError(f"mismatch scale {mismatch.scale} outside [0, 1)")
    rng = np.random.default_rng(mismatch.seed)
    out = nominal
    for path in PERTURBED:

        def scale(v: Any) -> Any:
            if isinstance(v, tuple):
                return tuple(float(x * rng.uniform(1 - mismatch.scale, 1 + mismatch.scale)) for x in v)
            return float(v * rng.uniform(1 - mismatch.scale, 1 + mismatch.scale))

        out = _replace_path(out, path.split("."), scale)
    return out
