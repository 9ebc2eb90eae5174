"""Parameters of the 6-DOF arm (seed 002)."""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import SEED_ARM, SEED_FORCEPS, group, param
from pneuma.robot.model.params._common import _DEG, _deg


@dataclass(frozen=True)
class ArmGeometry:
    """Link lengths of eq. (1) (seed 002 gives none; chosen for a 4 kg bedside arm, section 5)."""

    L1_m: float = param(
        0.30,
        f"{SEED_ARM} eq. (1) L1; not given: with L2, the shortest links whose "
        "workspace holds the whole pivot cone about the default RCM",
    )
    L2_m: float = param(0.30, f"{SEED_ARM} eq. (1) L2; not given: forearm as long as the upper arm")
    l2_m: float = param(
        0.03, f"{SEED_ARM} eq. (1) l2; not given: 30 mm offset, the radius of the J2 pulley housing"
    )
    Lt_m: float = param(
        0.40,
        f"{SEED_ARM} eq. (1) Lt; not given: 300 mm forceps shaft "
        f"({SEED_FORCEPS} 2.1) plus a 100 mm driving unit",
    )


@dataclass(frozen=True)
class ArmMasses:
    """Masses and centres of gravity of eq. (12) (not given in seed 002)."""

    M1_kg: float = param(
        0.6,
        f"{SEED_ARM} eq. (12) M1; not given: light upper arm, the arm is "
        "4 kg with its actuators on the base (section 2.1)",
    )
    M2_kg: float = param(1.2, f"{SEED_ARM} eq. (12) M2; not given: forearm with the J3/J4 actuators")
    Lg1_m: float = param(0.15, f"{SEED_ARM} eq. (12) Lg1; not given: mid-length of L1")
    Lg2_m: float = param(
        0.08, f"{SEED_ARM} eq. (12) Lg2; not given: the J3/J4 actuators sit close to J2 (section 2.2)"
    )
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

    J1: SliderCrank = param(
        SliderCrank(0.03, 0.07, 130 * _DEG, 0.060),
        f"{SEED_ARM} eq. (11); not given: 30 mm crank, pivot 70 mm away, so the "
        "60 mm stroke spans the J1 range at crank angles 30-150 deg",
    )
    J2: SliderCrank = param(
        SliderCrank(0.03, 0.07, 82.5 * _DEG, 0.060),
        f"{SEED_ARM} eq. (11); not given: as J1, centred on the J2 range",
    )
    J4: SliderCrank = param(
        SliderCrank(0.02, 0.045, 90 * _DEG, 0.045),
        f"{SEED_ARM} eq. (11); not given: a smaller crank in the wrist unit",
    )


@dataclass(frozen=True)
class GravityCompensation:
    """Gas spring on J1 and springs on J2 (seed 002 eq. (13), Fig. 5)."""

    a_m: float = param(0.05, f"{SEED_ARM} eq. (13) a; not given: gas-spring mount on the upper arm")
    b_m: float = param(0.15, f"{SEED_ARM} eq. (13) b; not given: gas-spring mount on the base")
    f_gs_n: float = param(
        70.0,
        f"{SEED_ARM} eq. (13) f_gs; not given: balances eq. (12) for J1, with the forceps, at the "
        "nominal pose; the cylinder carries the rest (1.4 N m with the arm horizontal)",
    )
    k_s_n_per_m: float = param(
        800.0,
        f"{SEED_ARM} eq. (13) k_s; not given: two springs balancing "
        "most of the J2 gravity torque over its range",
    )
    d_n_m: float = param(
        0.025,
        f"{SEED_ARM} eq. (13) d_n; not given: spring natural length, "
        "shorter than the J2 cylinder length everywhere",
    )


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
        _deg(-90, -100, -60, -135, -75, -150),
        "not given: vane motors (J0, J3, J5) within their rotation; slider cranks (J1, J2, J4) "
        "within crank angles 5-175 deg of ArmDrives, J4 within 15-165 deg (near its dead points "
        "the crank cannot lift the instrument)",
    )
    q_max_rad: tuple[float, ...] = param(_deg(90, 20, 75, 135, 75, 150), "see q_min_rad")
    qd_max_rad_s: tuple[float, ...] = param(
        (1.0, 1.0, 1.0, 2.0, 2.0, 3.0),
        "not given: below the Raven II 3 rad/s limit; the proximal joints slower, as the arm's "
        "control bandwidth is low (seed 002 4.3)",
    )
    qdd_max_rad_s2: tuple[float, ...] = param(
        (3.0, 3.0, 3.0, 6.0, 6.0, 10.0),
        "not given: setpoint accelerations well within the drives' torque over the joints' inertia "
        "(the 15 deg, 0.2 Hz pivot of seed 002 4.3 needs under 0.5 rad/s^2)",
    )


@dataclass(frozen=True)
class ArmParams:
    geometry: ArmGeometry = group(ArmGeometry)
    masses: ArmMasses = group(ArmMasses)
    drives: ArmDrives = group(ArmDrives)
    gravity_compensation: GravityCompensation = group(GravityCompensation)
    instrument: Instrument = group(Instrument)
    yaw_inertia: YawInertia = group(YawInertia)
    limits: ArmLimits = group(ArmLimits)
