"""Parameters of the 3-DOF wrist forceps (seed 000)."""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import SEED_FORCEPS, param
from pneuma.robot.model.params._common import _deg


@dataclass(frozen=True)
class ForcepsParams:
    """The 3-DOF wrist forceps (seed 000)."""

    l1_m: float = param(8.8e-3, f"{SEED_FORCEPS} 2.1: length of the first joint, 8.8 mm")
    l2_m: float = param(
        12e-3,
        f"{SEED_FORCEPS} eq. (8) l2; not given: 12 mm gripper finger, within the 8 mm shaft's proportions",
    )
    r1_m: float = param(
        3.0e-3,
        f"{SEED_FORCEPS} eq. (2) r1; not given: the +/-90 deg of q1 then takes 9.4 mm of rod "
        "travel, within the 10 mm potentiometer (3.1)",
    )
    rgL_m: float = param(
        2.2e-3,
        f"{SEED_FORCEPS} eq. (2) r_gL; not given: a finger's +/-120 deg (q2 +/- q3/2) within the "
        "10 mm potentiometer",
    )
    rgR_m: float = param(2.2e-3, f"{SEED_FORCEPS} eq. (2) r_gR; as r_gL")
    q_min_rad: tuple[float, ...] = param(
        _deg(-90, -90, 0), f"{SEED_FORCEPS} 2.1: q1 +/-90 deg; q2 as q1; q3 (opening) from closed"
    )
    q_max_rad: tuple[float, ...] = param(
        _deg(90, 90, 60), f"{SEED_FORCEPS} 2.1; opening up to 60 deg, the sinusoid of 4.2 plus margin"
    )
    C1_nm_s_per_rad: float = param(1.0e-3, f"{SEED_FORCEPS} Table 1: C_1 = 1.0 mN m s/rad")
    Cg_nm_s_per_rad: float = param(0.05e-3, f"{SEED_FORCEPS} Table 1: C_gL = C_gR = 0.05 mN m s/rad")
    D1_nm: float = param(9.0e-3, f"{SEED_FORCEPS} Table 1: D_1 = 9.0 mN m")
    Dg_nm: float = param(5.0e-3, f"{SEED_FORCEPS} Table 1: D_gL = D_gR = 5.0 mN m")
    mu_1: float = param(0.25, f"{SEED_FORCEPS} Table 1: mu = 0.25 (capstan factor of eq. (4))")
    singular_tolerance_m: float = param(
        3e-3,
        f"{SEED_FORCEPS} eq. (8): a lever arm below 3 mm is treated as singular: the observer's torques "
        "carry a few mN m of friction-model residual, which a shorter lever turns into newtons (fx "
        "along a nearly straight shaft); fy and fz keep levers above 9 mm over the whole q1, q2 range",
    )
