"""Kinematics and statics of the 6-DOF arm (seed 002 sections 2.1-2.2, 3.2-3.3).

Joints q0..q5 in radians; frames and signs as stated in :mod:`pneuma.robot.model.params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.arm_frames import FRAME_ROWS
from pneuma.robot.model.arm_frames import frames_core as frames_core  # the plant compiles it from here
from pneuma.robot.model.arm_ik import (
    IK_NEEDS_FIT,
    IK_ORIENTATION_TOLERANCE_RAD,
    IK_POSITION_TOLERANCE_M,
    ik_core,
    planar_residual_core,
)
from pneuma.robot.model.params import NOMINAL, ArmParams, SliderCrank
from pneuma.robot.model.rotations import Mat3, angle_between, elementary
from scipy.optimize import least_squares

Vec = NDArray[np.float64]

JOINT_NAMES = ("q0", "q1", "q2", "q3", "q4", "q5")


def _as_joints(q: Vec | list[float] | tuple[float, ...]) -> Vec:
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape != (6,):
        raise ValueError(f"arm joints must be 6 angles q0..q5 in rad, got shape {arr.shape}")
    return arr


# ------------------------------------------------------------------------------ forward kinematics
@dataclass(frozen=True)
class ArmPose:
    """Forward kinematics of one joint vector, with the intermediate frames (all in ``base``)."""

    p_base_tip: Vec
    R_base_tip: Mat3
    p_base_wrist: Vec
    p_base_elbow: Vec
    R_base_joint: NDArray[np.float64]
    """(6, 3, 3): the frame each joint turns in, R0, R0, R0, R0 R2, R0 R2 R3, R0 R2 R3 R4."""


def forward(q: Vec | list[float] | tuple[float, ...], arm: ArmParams = NOMINAL.arm) -> ArmPose:
    """Tip position eq. (1) and orientation eq. (2) of seed 002.

    P_t = R0 (R1 [0 L1 0]' + R2 ([0 L2 -l2]' + R3 R4 [0 Lt 0]')),  R_t = R0 R2 R3 R4 R5.
    q1 does not enter R_t: the timing pulley keeps the forearm angle q2 absolute.
    """
    q = _as_joints(q)
    g = arm.geometry
    R0, R1, R2, R3, R4, R5 = elementary("zxxyxy", q)
    elbow = R0 @ (R1 @ np.array([0.0, g.L1_m, 0.0]))
    wrist = elbow + R0 @ R2 @ np.array([0.0, g.L2_m, -g.l2_m])
    R_w = R0 @ R2 @ R3 @ R4
    tip = wrist + R_w @ np.array([0.0, g.Lt_m, 0.0])
    R02 = R0 @ R2
    R_joint = np.stack([np.eye(3), R0, R0, R02, R02 @ R3, R_w])
    return ArmPose(
        p_base_tip=tip, R_base_tip=R_w @ R5, p_base_wrist=wrist, p_base_elbow=elbow, R_base_joint=R_joint
    )


_JOINT_AXES = np.array(
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
)


def point_jacobian(pose: ArmPose, p_base_point: Vec) -> NDArray[np.float64]:
    """d p / d q (3, 6) of a point fixed to the instrument (after J5), for a pose from :func:`forward`.

    Geometric columns z_i x (p - o_i), except J1: through the timing pulley it translates the
    forearm without turning it, so its column is z_1 x (elbow - o_1).
    """
    p = np.asarray(p_base_point, dtype=np.float64)
    axes = np.einsum("kij,kj->ki", pose.R_base_joint, _JOINT_AXES)
    origins = np.stack(
        [np.zeros(3), np.zeros(3), pose.p_base_elbow, pose.p_base_wrist, pose.p_base_wrist, pose.p_base_wrist]
    )
    levers = p - origins
    levers[1] = pose.p_base_elbow
    a, b = axes, levers  # cross products of the six pairs at once
    J = np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )
    return J


def shaft_axis(R_base_tip: Mat3) -> Vec:
    """The tool shaft direction in ``base``: the tip frame's +y axis (seed 002 eq. (1), (14))."""
    return np.asarray(R_base_tip[:, 1], dtype=np.float64)


def within_limits(q: Vec, arm: ArmParams = NOMINAL.arm, margin_rad: float = 0.0) -> bool:
    lo = np.asarray(arm.limits.q_min_rad) + margin_rad
    hi = np.asarray(arm.limits.q_max_rad) - margin_rad
    return bool(np.all(q >= lo) and np.all(q <= hi))


def limit_violations(q: Vec, arm: ArmParams = NOMINAL.arm) -> list[str]:
    """Human-readable list of the joints outside their limits, with the limits."""
    out = []
    for i, (v, lo, hi) in enumerate(zip(q, arm.limits.q_min_rad, arm.limits.q_max_rad, strict=True)):
        if v < lo - 1e-12 or v > hi + 1e-12:
            out.append(
                f"{JOINT_NAMES[i]} = {math.degrees(v):.1f} deg outside "
                f"[{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg"
            )
    return out


# ------------------------------------------------------------------------------ inverse kinematics
@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`inverse`: the joints, how well they reach the target, and why not."""

    joints_rad: Vec
    residual_m: float
    orientation_residual_rad: float
    reachable: bool
    reason: str
    """Empty when reachable; otherwise which limit or which part of the workspace failed."""


def inverse(
    p_base_tip: Vec, R_base_tip: Mat3, arm: ArmParams = NOMINAL.arm, q_seed: Vec | None = None
) -> IKResult:
    """Joint angles that put the tip at ``p_base_tip`` with orientation ``R_base_tip``.

    Follows seed 002 eq. (3)-(10): the wrist point eq. (3); q0 eq. (4) (atan2(-x_w, y_w) for the
    right-handed R0 used here); the J1-J2 plane problem eq. (5)-(6), solved in closed form for both
    elbow branches, by a bounded least-squares minimisation of E_ref within the joint limits
    when neither reaches the wrist point; the wrist eq. (7)-(10). Among the candidates the one
    within limits nearest to ``q_seed`` (default: the nominal pivot pose) wins. The residual is
    checked by forward kinematics. The equations in scalars: :func:`pneuma.robot.model.arm_ik.ik_core`.
    """
    p_base_tip = np.asarray(p_base_tip, dtype=np.float64)
    R_base_tip = np.asarray(R_base_tip, dtype=np.float64)
    if p_base_tip.shape != (3,) or R_base_tip.shape != (3, 3):
        raise ValueError("inverse() takes a 3-vector position and a 3x3 rotation")
    if not (np.all(np.isfinite(p_base_tip)) and np.all(np.isfinite(R_base_tip))):
        raise ValueError("inverse() needs finite numbers")
    seed = np.asarray(NOMINAL.pivot.nominal_joints_rad if q_seed is None else q_seed, dtype=np.float64)
    g, lim = arm.geometry, arm.limits
    lo, hi = np.asarray(lim.q_min_rad), np.asarray(lim.q_max_rad)

    planar = np.empty((2, 2))
    frames = np.empty((FRAME_ROWS, 3))
    best = np.empty(6)
    args = (p_base_tip, R_base_tip, g.L1_m, g.L2_m, g.l2_m, g.Lt_m, lo, hi, seed, planar)
    status, _, _, y, z = ik_core(*args, False, frames, best)
    if status == IK_NEEDS_FIT:
        # Outside the reach within the limits: the nearest point by a bounded minimisation of E_ref
        # eq. (6), from the better closed form.
        def e_ref(x: Vec) -> Vec:
            return np.array(planar_residual_core(x[0], x[1], y, z, g.L1_m, g.L2_m, g.l2_m))

        start = min(planar, key=lambda x: float(np.linalg.norm(e_ref(x))))
        sol = least_squares(e_ref, start, bounds=(lo[1:3], hi[1:3]), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        planar[0] = sol.x
        ik_core(*args, True, frames, best)
    pose = forward(best, arm)
    residual = float(np.linalg.norm(pose.p_base_tip - p_base_tip))
    ang = angle_between(pose.R_base_tip, R_base_tip)
    reasons = limit_violations(best, arm)
    if residual > IK_POSITION_TOLERANCE_M:
        reach = math.hypot(y, z)
        reasons.insert(
            0,
            f"the wrist point is {reach * 1000:.1f} mm from J1, outside the arm's "
            f"reach within the J1/J2 limits (tip misses by {residual * 1000:.2f} mm)",
        )
    elif ang > IK_ORIENTATION_TOLERANCE_RAD:
        reasons.insert(0, f"the orientation cannot be reached (off by {math.degrees(ang):.2f} deg)")
    return IKResult(
        joints_rad=best,
        residual_m=residual,
        orientation_residual_rad=ang,
        reachable=not reasons,
        reason="; ".join(reasons),
    )


# ------------------------------------------------------------------------------------------ statics
# The *_core functions take plain floats and use only ``math``: the plant compiles these very
# functions with numba, so the simulation and the controllers share one statement of each equation.


def slider_crank_core(q: float, r: float, a: float, offset: float) -> tuple[float, float]:
    """Cylinder length d and drive Jacobian J_a = dd/dq of seed 002 eq. (11), Fig. 4.

    The cylinder swings about a pivot at a from the joint and drives a crank of radius r at angle
    q + offset: d = sqrt(r^2 + a^2 - 2 r a cos(q + offset)), J_a = r a sin(q + offset) / d.
    """
    phi = q + offset
    d = math.sqrt(r * r + a * a - 2.0 * r * a * math.cos(phi))
    return d, r * a * math.sin(phi) / d


def gravity_core(
    q1: float, q2: float, M1: float, Lg1: float, M2: float, L1: float, Lg2: float, lg2: float, g: float
) -> tuple[float, float]:
    """Holding torques of the arm's weight, seed 002 eq. (12)."""
    return (M1 * Lg1 + M2 * L1) * g * math.cos(q1), M2 * g * (Lg2 * math.cos(q2) + lg2 * math.sin(q2))


def compensation_core(
    q1: float,
    q2: float,
    a: float,
    b: float,
    f_gs: float,
    k_s: float,
    r2: float,
    a2: float,
    off2: float,
    d_n: float,
) -> tuple[float, float]:
    """Raising torques of the gas spring (J1) and the springs (J2), seed 002 eq. (13)."""
    tau1 = a * b * math.cos(q1) * f_gs / math.sqrt(a * a + b * b + 2.0 * a * b * math.sin(q1))
    phi = q2 + off2
    d2 = math.sqrt(r2 * r2 + a2 * a2 - 2.0 * r2 * a2 * math.cos(phi))
    return tau1, k_s * (r2 * a2 * math.sin(phi) / d2) * (d2 - d_n)


def instrument_core(
    q1: float,
    q2: float,
    q3: float,
    q4: float,
    m: float,
    Ltg: float,
    L1: float,
    L2: float,
    l2: float,
    g: float,
) -> tuple[float, float, float, float]:
    """Holding torques of the mounted instrument on J1..J4, seed 002 eq. (19).

    The fourth row is printed L_tg (-S2 S3 + C2 C3 C4); the gradient of the instrument's potential
    energy (its centre of gravity at wrist + R0 R2 R3 R4 [0 L_tg 0]') gives L_tg (-S2 S4 + C2 C3 C4),
    which is used: the printed S3 is taken as a misprint of S4 (they agree at q3 = q4).
    """
    S2, C2, S3, C3, S4, C4 = (
        math.sin(q2),
        math.cos(q2),
        math.sin(q3),
        math.cos(q3),
        math.sin(q4),
        math.cos(q4),
    )
    mg = m * g
    return (
        mg * L1 * math.cos(q1),
        mg * (L2 * C2 + l2 * S2 + Ltg * (C2 * C4 - S2 * C3 * S4)),
        -mg * Ltg * C2 * S3 * S4,
        mg * Ltg * (-S2 * S4 + C2 * C3 * C4),
    )


def yaw_inertia_core(
    q1: float,
    q2: float,
    I0z: float,
    I1y: float,
    I1z: float,
    I1yz: float,
    I2y: float,
    I2z: float,
    I2yz: float,
) -> float:
    """Yaw inertia of seed 002 eq. (26) in the form Table 2 was fitted in (see :func:`yaw_inertia`)."""
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    return (
        I0z
        + I1y * s1 * s1
        + I1z * c1 * c1
        - 2.0 * I1yz * s1 * c1
        + I2y * s2 * s2
        + I2z * c2 * c2
        - 2.0 * I2yz * s2 * c2
    )


def cylinder_length(q: float, drive: SliderCrank) -> float:
    """Length d of a slider-crank cylinder at joint angle q (seed 002 Fig. 4)."""
    return slider_crank_core(q, drive.r_m, drive.a_m, drive.offset_rad)[0]


def drive_jacobian(q: float, drive: SliderCrank) -> float:
    """J_a of seed 002 eq. (11): tau = J_a f, J_a = dd/dq, in metres."""
    return slider_crank_core(q, drive.r_m, drive.a_m, drive.offset_rad)[1]


def gravity_torque(q: Vec, arm: ArmParams = NOMINAL.arm) -> Vec:
    """Holding torques [tau_g1, tau_g2] of the arm's own weight, seed 002 eq. (12), N m."""
    m = arm.masses
    return np.array(
        gravity_core(
            float(q[1]),
            float(q[2]),
            m.M1_kg,
            m.Lg1_m,
            m.M2_kg,
            arm.geometry.L1_m,
            m.Lg2_m,
            m.lg2_m,
            m.g_m_per_s2,
        )
    )


def compensation_torque(q: Vec, arm: ArmParams = NOMINAL.arm) -> Vec:
    """Torques [tau_gc1, tau_gc2] the gas spring and the springs apply, seed 002 eq. (13), N m.

    tau_gc1 = a b C1 f_gs / sqrt(a^2 + b^2 + 2 a b S1),  tau_gc2 = k_s J_a2 (d2 - d_n).
    Positive raises the arm, so the holding torque left to the actuators is tau_g - tau_gc.
    """
    gc, d2 = arm.gravity_compensation, arm.drives.J2
    return np.array(
        compensation_core(
            float(q[1]),
            float(q[2]),
            gc.a_m,
            gc.b_m,
            gc.f_gs_n,
            gc.k_s_n_per_m,
            d2.r_m,
            d2.a_m,
            d2.offset_rad,
            gc.d_n_m,
        )
    )


def instrument_torque(q: Vec, arm: ArmParams = NOMINAL.arm) -> Vec:
    """Holding torques [tau_1..tau_4] of the mounted instrument, seed 002 eq. (19), N m."""
    inst, geo = arm.instrument, arm.geometry
    return np.array(
        instrument_core(
            float(q[1]),
            float(q[2]),
            float(q[3]),
            float(q[4]),
            inst.m_kg,
            inst.Ltg_m,
            geo.L1_m,
            geo.L2_m,
            geo.l2_m,
            arm.masses.g_m_per_s2,
        )
    )


def gravity_feedforward(q: Vec, arm: ArmParams = NOMINAL.arm, with_instrument: bool = True) -> Vec:
    """Feedforward holding torques for J0..J5, seed 002 eq. (18) plus eq. (19), N m.

    Eq. (18) writes tau_ga = tau_g + tau_gc with tau_gc counted as a load; with the spring torque of
    :func:`compensation_torque` counted as raising, that is tau_g - tau_gc. The instrument term of
    eq. (19) is added when ``with_instrument``.
    """
    q = _as_joints(q)
    out = np.zeros(6)
    out[1:3] = gravity_torque(q, arm) - compensation_torque(q, arm)
    if with_instrument:
        out[1:5] += instrument_torque(q, arm)
    return out


def yaw_inertia(q1: float, q2: float, arm: ArmParams = NOMINAL.arm) -> float:
    """Yaw inertia I(q1, q2) of seed 002 eq. (26) with the Table 2 parameters, kg m^2.

    I = I0z + I1y S1^2 + I1z C1^2 - 2 I1yz S1 C1 + I2y S2^2 + I2z C2^2 - 2 I2yz S2 C2, the form
    Table 2 was fitted in (the mass terms of the first line of eq. (26) folded into I1z, I2z; its
    "I1z C2^2" is read as I2z C2^2).
    """
    y = arm.yaw_inertia
    return yaw_inertia_core(
        q1, q2, y.I0z_kg_m2, y.I1y_kg_m2, y.I1z_kg_m2, y.I1yz_kg_m2, y.I2y_kg_m2, y.I2z_kg_m2, y.I2yz_kg_m2
    )


def yaw_inertia_regressor(q1: float, q2: float) -> Vec:
    """Row phi with I(q1, q2) = phi . theta, theta = (I0z, I1y, I1z, I1yz, I2y, I2z, I2yz)."""
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    return np.array([1.0, s1 * s1, c1 * c1, -2.0 * s1 * c1, s2 * s2, c2 * c2, -2.0 * s2 * c2])


def yaw_inertia_vector(arm: ArmParams = NOMINAL.arm) -> Vec:
    y = arm.yaw_inertia
    return np.array(
        [y.I0z_kg_m2, y.I1y_kg_m2, y.I1z_kg_m2, y.I1yz_kg_m2, y.I2y_kg_m2, y.I2z_kg_m2, y.I2yz_kg_m2]
    )
