"""Parameters of the grasping master-slave (seed 001)."""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import SEED_GRASPER, group, param
from pneuma.robot.model.params._common import _DEG


@dataclass(frozen=True)
class MasterHandleParams:
    """The bellows slider-lever handle (seed 001 section 3, eq. (1)-(2))."""

    L_m: float = param(
        0.037,
        f"{SEED_GRASPER} eq. (1) L; not given: with x_o, an 8 deg handle "
        "range over the 5.2 mm bellows travel and 0.64 N m from 17 N (0.7 in 3)",
    )
    x_o_m: float = param(0.004, f"{SEED_GRASPER} eq. (1) x_o; not given: see L_m")
    x_m_max_m: float = param(5.2e-3, f"{SEED_GRASPER} 3: bellows displacement 5.2 mm fully closed")
    bellows_k_n_per_m: float = param(2500.0, f"{SEED_GRASPER} 3: K_b = 2.5 N/mm")
    bellows_diameter_m: float = param(15e-3, f"{SEED_GRASPER} 3: inner diameter 15 mm")
    bellows_max_pressure_pa: float = param(100e3, f"{SEED_GRASPER} 3: withstands 0.1 MPa")


@dataclass(frozen=True)
class SlaveGripperParams:
    """The slave slider-crank gripper (seed 001 section 4, eq. (3)-(4))."""

    r_m: float = param(2.4e-3, f"{SEED_GRASPER} 4: r = 2.4 mm")
    phi_max_rad: float = param(50 * _DEG, f"{SEED_GRASPER} eq. (3): maximum opening 50 deg")
    x_s_max_m: float = param(1.84e-3, f"{SEED_GRASPER} 4: piston travel 1.84 mm")
    tau_max_nm: float = param(0.080, f"{SEED_GRASPER} 4: maximum grasp torque 80 mN m")
    finger_length_m: float = param(0.027, f"{SEED_GRASPER} 4: gripper length 27 mm")


@dataclass(frozen=True)
class GrasperParams:
    master: MasterHandleParams = group(MasterHandleParams)
    slave: SlaveGripperParams = group(SlaveGripperParams)
    alpha_1: float = param(1.84 / 5.2, f"{SEED_GRASPER} eq. (13): alpha = 1.84/5.2")
