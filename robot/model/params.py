"""Every nominal parameter of the robot, in one place.

Each field carries its unit in its name's suffix and its source: the seed paper (``seed 000`` is the
wrist forceps, ``seed 001`` the grasping master-slave, ``seed 002`` the arm; see
``../shared/seeds/INDEX.md``) with the equation or table, or, where the seeds give no value, the reason
the value was chosen. ``pneuma model`` prints all of them.

Sign conventions, stated once:
- ``base``: origin on the yaw axis of J0 at the shoulder, +z up, +y forward (seed 002 Fig. 2).
- Elementary rotations are right-handed: R0 = Rz(q0), R1 = Rx(q1), R2 = Rx(q2), R3 = Ry(q3),
  R4 = Rx(q4), R5 = Ry(q5). This is the only assignment under which seed 002 eq. (19) follows from
  eq. (1); q2 is absolute (timing pulley, seed 002 section 2.1). Positive q1, q2 raise the arm.
- "Holding torque": the gravity functions return the torque an actuator must supply to hold a pose.
- Quaternions are (w, x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneuma.robot.model._param import SEED_ARM, SEED_FORCEPS, SEED_GRASPER, group, param

_DEG = math.pi / 180.0


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(v * _DEG for v in values)


# --------------------------------------------------------------------------------------------- arm
@dataclass(frozen=True)
class ArmGeometry:
    """Link lengths of eq. (1) (seed 002 gives none; chosen for a 4 kg bedside arm, section 5)."""

    L1_m: float = param(0.30, f"{SEED_ARM} eq. (1) L1; not given: with L2, the shortest links whose "
                        "workspace holds the whole pivot cone about the default RCM")
    L2_m: float = param(0.30, f"{SEED_ARM} eq. (1) L2; not given: forearm as long as the upper arm")
    l2_m: float = param(0.03, f"{SEED_ARM} eq. (1) l2; not given: 30 mm offset, the radius of the "
                        "J2 pulley housing")
    Lt_m: float = param(0.40, f"{SEED_ARM} eq. (1) Lt; not given: 300 mm forceps shaft "
                        f"({SEED_FORCEPS} 2.1) plus a 100 mm driving unit")


@dataclass(frozen=True)
class ArmMasses:
    """Masses and centres of gravity of eq. (12) (not given in seed 002)."""

    M1_kg: float = param(0.6, f"{SEED_ARM} eq. (12) M1; not given: light upper arm, the arm is "
                         "4 kg with its actuators on the base (section 2.1)")
    M2_kg: float = param(1.2, f"{SEED_ARM} eq. (12) M2; not given: forearm with the J3/J4 actuators")
    Lg1_m: float = param(0.15, f"{SEED_ARM} eq. (12) Lg1; not given: mid-length of L1")
    Lg2_m: float = param(0.08, f"{SEED_ARM} eq. (12) Lg2; not given: the J3/J4 actuators sit close "
                         "to J2 (section 2.2)")
    lg2_m: float = param(0.01, f"{SEED_ARM} eq. (12) lg2; not given: small offset like l2")
    g_m_per_s2: float = param(9.81, "standard gravity")


@dataclass(frozen=True)
class SliderCrank:
    """One slider-crank drive (seed 002 eq. (11), Fig. 4).

    The cylinder swings about a pivot at ``a_m`` from the joint axis and drives a crank of radius
    ``r_m``; the crank angle is ``q + offset_rad``, so the cylinder length is
    d(q) = sqrt(r^2 + a^2 - 2 r a cos(q + offset)) and J_a = dd/dq = r a sin(q + offset) / d.
    """

    r_m: float
    a_m: float
    offset_rad: float
    stroke_m: float


@dataclass(frozen=True)
class ArmDrives:
    """Slider-crank drives of J1, J2 (SMC CJ2XD16-60Z) and J4 (seed 002 section 2.2)."""

    J1: SliderCrank = param(SliderCrank(0.03, 0.07, 130 * _DEG, 0.060),
                            f"{SEED_ARM} eq. (11); not given: 30 mm crank, pivot 70 mm away, so the "
                            "60 mm stroke spans the J1 range at crank angles 30-150 deg")
    J2: SliderCrank = param(SliderCrank(0.03, 0.07, 82.5 * _DEG, 0.060),
                            f"{SEED_ARM} eq. (11); not given: as J1, centred on the J2 range")
    J4: SliderCrank = param(SliderCrank(0.02, 0.045, 90 * _DEG, 0.045),
                            f"{SEED_ARM} eq. (11); not given: a smaller crank in the wrist unit")


@dataclass(frozen=True)
class GravityCompensation:
    """Gas spring on J1 and springs on J2 (seed 002 eq. (13), Fig. 5)."""

    a_m: float = param(0.05, f"{SEED_ARM} eq. (13) a; not given: gas-spring mount on the upper arm")
    b_m: float = param(0.15, f"{SEED_ARM} eq. (13) b; not given: gas-spring mount on the base")
    f_gs_n: float = param(93.0, f"{SEED_ARM} eq. (13) f_gs; not given: balances eq. (12) for J1 with "
                          "the arm horizontal")
    k_s_n_per_m: float = param(800.0, f"{SEED_ARM} eq. (13) k_s; not given: two springs balancing "
                               "most of the J2 gravity torque over its range")
    d_n_m: float = param(0.025, f"{SEED_ARM} eq. (13) d_n; not given: spring natural length, "
                         "shorter than the J2 cylinder length everywhere")


@dataclass(frozen=True)
class Instrument:
    """The forceps mounted on the end effector (seed 002 section 4.3, eq. (19))."""

    m_kg: float = param(0.115, f"{SEED_ARM} 4.3: forceps mass measured as 115 g")
    Ltg_m: float = param(0.247, f"{SEED_ARM} 4.3: wrist to forceps centre of gravity, 247 mm")


@dataclass(frozen=True)
class YawInertia:
    """Yaw inertia parameters of eq. (26) (seed 002 Table 2, in g m^2 there, SI here)."""

    I0z_kg_m2: float = param(5.89e-3, f"{SEED_ARM} Table 2")
    I1y_kg_m2: float = param(7.35e-3, f"{SEED_ARM} Table 2")
    I1z_kg_m2: float = param(99.1e-3, f"{SEED_ARM} Table 2")
    I1yz_kg_m2: float = param(16.9e-3, f"{SEED_ARM} Table 2")
    I2y_kg_m2: float = param(34.9e-3, f"{SEED_ARM} Table 2")
    I2z_kg_m2: float = param(68.6e-3, f"{SEED_ARM} Table 2")
    I2yz_kg_m2: float = param(35.0e-3, f"{SEED_ARM} Table 2")
    B_nm_s_per_rad: float = param(0.17, f"{SEED_ARM} Table 2: yaw viscosity")


@dataclass(frozen=True)
class ArmLimits:
    """Joint limits (not given in seed 002; chosen from the actuator types)."""

    q_min_rad: tuple[float, ...] = param(
        _deg(-90, -100, -60, -135, -85, -150),
        "not given: vane motors (J0, J3, J5) within their rotation; slider cranks (J1, J2, J4) "
        "within crank angles 5-175 deg of ArmDrives")
    q_max_rad: tuple[float, ...] = param(_deg(90, 20, 75, 135, 85, 150), "see q_min_rad")
    qd_max_rad_s: tuple[float, ...] = param(
        (1.0, 1.0, 1.0, 2.0, 2.0, 3.0),
        "not given: below the Raven II 3 rad/s limit; the proximal joints slower, as the arm's "
        "control bandwidth is low (seed 002 4.3)")


@dataclass(frozen=True)
class ArmParams:
    geometry: ArmGeometry = group(ArmGeometry)
    masses: ArmMasses = group(ArmMasses)
    drives: ArmDrives = group(ArmDrives)
    gravity_compensation: GravityCompensation = group(GravityCompensation)
    instrument: Instrument = group(Instrument)
    yaw_inertia: YawInertia = group(YawInertia)
    limits: ArmLimits = group(ArmLimits)


# ------------------------------------------------------------------------------------------- pivot
@dataclass(frozen=True)
class PivotParams:
    """The virtual RCM (seed 002 section 2.3, eq. (14)-(17)) and its allowed motion."""

    nominal_joints_rad: tuple[float, ...] = param(
        _deg(0, -60, 30, 0, -30, 0),
        "not given: upper arm lowered 60 deg, forearm raised 30 deg, wrist pitched down so the shaft is "
        f"horizontal along +y, the zero pivot of {SEED_ARM} eq. (33)-(35)")
    nominal_depth_m: float = param(0.10, "not given: 100 mm of the shaft inside the trocar")
    yaw_range_rad: tuple[float, ...] = param(_deg(-30, 30), f"not given: twice the 15 deg of "
                                             f"{SEED_ARM} eq. (33)")
    pitch_range_rad: tuple[float, ...] = param(_deg(-25, 25), "not given: the arm's reach below "
                                               "the trocar bounds pitch to +/-25 deg")
    depth_range_m: tuple[float, ...] = param(
        (0.045, 0.18), "45 mm minimum from the RCM, as the dVRK requires before Cartesian motion; "
        "180 mm maximum insertion, within the arm's reach at every pivot in the cone")
    roll_range_rad: tuple[float, ...] = param(_deg(-90, 90), "not given: J5 range with margin")
    cone_half_angle_rad: float = param(35 * _DEG, "not given: the shaft's angle from the nominal "
                                       "axis, a little wider than the yaw/pitch box corners")


# ----------------------------------------------------------------------------------------- forceps
@dataclass(frozen=True)
class ForcepsParams:
    """The 3-DOF wrist forceps (seed 000)."""

    l1_m: float = param(8.8e-3, f"{SEED_FORCEPS} 2.1: length of the first joint, 8.8 mm")
    l2_m: float = param(12e-3, f"{SEED_FORCEPS} eq. (8) l2; not given: 12 mm gripper finger, "
                        "within the 8 mm shaft's proportions")
    r1_m: float = param(4.0e-3, f"{SEED_FORCEPS} eq. (2) r1; not given: wire path radius half "
                        "the 8 mm shaft diameter")
    rgL_m: float = param(3.0e-3, f"{SEED_FORCEPS} eq. (2) r_gL; not given: gripper pulley radius")
    rgR_m: float = param(3.0e-3, f"{SEED_FORCEPS} eq. (2) r_gR; as r_gL")
    q_min_rad: tuple[float, ...] = param(_deg(-90, -90, 0), f"{SEED_FORCEPS} 2.1: q1 +/-90 deg; "
                                         "q2 as q1; q3 (opening) from closed")
    q_max_rad: tuple[float, ...] = param(_deg(90, 90, 60), f"{SEED_FORCEPS} 2.1; opening up to "
                                         "60 deg, the sinusoid of 4.2 plus margin")
    C1_nm_s_per_rad: float = param(1.0e-3, f"{SEED_FORCEPS} Table 1: C_1 = 1.0 mN m s/rad")
    Cg_nm_s_per_rad: float = param(0.05e-3, f"{SEED_FORCEPS} Table 1: C_gL = C_gR = 0.05 mN m s/rad")
    D1_nm: float = param(9.0e-3, f"{SEED_FORCEPS} Table 1: D_1 = 9.0 mN m")
    Dg_nm: float = param(5.0e-3, f"{SEED_FORCEPS} Table 1: D_gL = D_gR = 5.0 mN m")
    mu_1: float = param(0.25, f"{SEED_FORCEPS} Table 1: mu = 0.25 (capstan factor of eq. (4))")
    singular_tolerance_m: float = param(
        1e-4, f"{SEED_FORCEPS} eq. (8): a lever arm below 0.1 mm (under 1 % of l2) is singular")


# ----------------------------------------------------------------------------------------- grasper
@dataclass(frozen=True)
class MasterHandleParams:
    """The bellows slider-lever handle (seed 001 section 3, eq. (1)-(2))."""

    L_m: float = param(0.037, f"{SEED_GRASPER} eq. (1) L; not given: with x_o, an 8 deg handle "
                       "range over the 5.2 mm bellows travel and 0.64 N m from 17 N (0.7 in 3)")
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


# ------------------------------------------------------------------------------------------- robot
@dataclass(frozen=True)
class RobotParams:
    """The whole robot's nominal parameters: what the controllers believe."""

    arm: ArmParams = group(ArmParams)
    pivot: PivotParams = group(PivotParams)
    forceps: ForcepsParams = group(ForcepsParams)
    grasper: GrasperParams = group(GrasperParams)


NOMINAL = RobotParams()
"""The nominal parameter set. The plant may use a perturbed copy (``dataclasses.replace``)."""
