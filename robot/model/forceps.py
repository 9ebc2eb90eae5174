"""Kinematics, friction and force maps of the 3-DOF wrist forceps (seed 000 section 3).

Motion angles q = (q1, q2, q3): bend of the first joint, bend of the second joint, gripper opening.
Mechanical angles phi = (phi_1, phi_gL, phi_gR): first joint and the two gripper fingers.
Cylinder rod displacements x = (x1, x2, x3), metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.errors import SingularConfigurationError
from pneuma.robot.model.params import NOMINAL, ForcepsParams

Vec = NDArray[np.float64]

J_LINK = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 0.5], [0.0, 1.0, -1.0]])
"""q = J_link phi, seed 000 eq. (1)."""
J_LINK_INV = np.linalg.inv(J_LINK)
J_LINK_INV_T = np.linalg.inv(J_LINK.T)
"""tau_q = (J_link^T)^-1 tau_phi, seed 000 eq. (6): [[1, 0, 0], [0, 1, 1], [0, 1/2, -1/2]]."""


def J_x(p: ForcepsParams = NOMINAL.forceps) -> Vec:
    """phi = J_x x, seed 000 eq. (2): diag(1/r1, 1/r_gL, 1/r_gR), rad/m."""
    return np.diag([1.0 / p.r1_m, 1.0 / p.rgL_m, 1.0 / p.rgR_m])


def phi_from_q(q: Vec) -> Vec:
    return np.asarray(J_LINK_INV @ np.asarray(q, dtype=np.float64))


def q_from_phi(phi: Vec) -> Vec:
    return np.asarray(J_LINK @ np.asarray(phi, dtype=np.float64))


def phi_from_x(x: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    return np.asarray(J_x(p) @ np.asarray(x, dtype=np.float64))


def x_from_phi(phi: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    return np.asarray(np.asarray(phi, dtype=np.float64) / np.diag(J_x(p)))


def tau_phi_from_cylinder_force(f_cyl_n: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    """Mechanical joint torques from cylinder forces, seed 000 eq. (3): tau_phi = (J_x^T)^-1 f."""
    # J_x is diagonal (1/r): its inverse transpose is diag(r)
    return np.asarray(np.asarray(f_cyl_n, dtype=np.float64) * np.array([p.r1_m, p.rgL_m, p.rgR_m]))


def cylinder_force_from_tau_phi(tau_phi_nm: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    """Inverse of eq. (3): f = J_x^T tau_phi."""
    return np.asarray(J_x(p).T @ np.asarray(tau_phi_nm, dtype=np.float64))


def tau_q_from_tau_phi(tau_phi_nm: Vec) -> Vec:
    """Torques about the motion angles, seed 000 eq. (6) (and eq. (7) for external torques)."""
    return np.asarray(J_LINK_INV_T @ np.asarray(tau_phi_nm, dtype=np.float64))


def friction_model(
    phi_dot_rad_s: Vec,
    q1_rad: float,
    C_nm_s_per_rad: Vec,
    D_nm: Vec,
    mu_1: float,
    velocity_deadband_rad_s: float = 0.0,
) -> Vec:
    """Joint dynamics Z of seed 000 eq. (4) for given C, D (per mechanical joint) and mu, N m.

    Z_1 = C_1 phi1' + D_1 sgn(phi1');  Z_g = C_g phi_g' + D_g sgn(phi_g') exp(2 mu |q1|) for both
    fingers: the capstan factor of the wires wrapping the first joint's pulleys. With a dead band,
    sgn is zero for |phi'| below it (the controller's use, so noise does not chatter the sign).
    """
    v = np.asarray(phi_dot_rad_s, dtype=np.float64)
    sgn = np.where(np.abs(v) > velocity_deadband_rad_s, np.sign(v), 0.0)
    return np.asarray(C_nm_s_per_rad) * v + coulomb_model(sgn, q1_rad, D_nm, mu_1)


def coulomb_model(direction: Vec, q1_rad: float, D_nm: Vec, mu_1: float) -> Vec:
    """The Coulomb part of eq. (4) for a direction in [-1, 1] per joint (capstan on the fingers)."""
    capstan = math.exp(2.0 * mu_1 * abs(q1_rad))
    return np.asarray(D_nm) * np.asarray(direction) * np.array([1.0, capstan, capstan])


def friction_torque(
    phi_dot_rad_s: Vec,
    q1_rad: float,
    p: ForcepsParams = NOMINAL.forceps,
    velocity_deadband_rad_s: float = 0.0,
) -> Vec:
    """Eq. (4) with the Table 1 parameters (see :func:`friction_model`), N m."""
    return friction_model(
        phi_dot_rad_s,
        q1_rad,
        np.array([p.C1_nm_s_per_rad, p.Cg_nm_s_per_rad, p.Cg_nm_s_per_rad]),
        np.array([p.D1_nm, p.Dg_nm, p.Dg_nm]),
        p.mu_1,
        velocity_deadband_rad_s,
    )


R_TOOL_FORCEPS = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""Orientation of the forceps frame of seed 000 Fig. 4 in the arm's ``tool_tip`` frame.

Forceps frame: x_f along the shaft, z_f the direction the first joint bends (q1 > 0), y_f the
direction the second joint bends (q2 > 0). ``tool_tip`` has the shaft along +y, so x_f = y_t,
y_f = -x_t, z_f = z_t. The first joint turns about +x_t, the second about the bent link's +z.
"""


def tip_core(q1: float, q2: float, l1: float, l2: float) -> tuple[float, float, float]:
    """Tip of the gripper relative to the first joint, in the forceps frame (plain floats).

    p = R1(q1) ([l1 0 0]' + Rz(q2) [l2 0 0]') = [(l1 + l2 c2) c1, l2 s2, (l1 + l2 c2) s1]: the 2-DOF
    serial link of seed 000 eq. (8), l1 the first joint, l2 the finger. Compiled by the plant.
    """
    r = l1 + l2 * math.cos(q2)
    return r * math.cos(q1), l2 * math.sin(q2), r * math.sin(q1)


def tip_jacobian_core(
    q1: float, q2: float, l1: float, l2: float
) -> tuple[float, float, float, float, float, float]:
    """J_a = d tip / d(q1, q2) row by row: (J11, J12, J21, J22, J31, J32). Compiled by the plant."""
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    r = l1 + l2 * c2
    return -r * s1, -l2 * s2 * c1, 0.0, l2 * c2, r * c1, -l2 * s2 * s1


def tip_position(q: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    """Tip of the gripper relative to the first joint, in the forceps frame, metres (:func:`tip_core`)."""
    return np.array(tip_core(float(q[0]), float(q[1]), p.l1_m, p.l2_m))


def tip_jacobian(q: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    """J_a = d tip_position / d(q1, q2), shape (3, 2): the Jacobian of seed 000 eq. (8)."""
    return np.array(tip_jacobian_core(float(q[0]), float(q[1]), p.l1_m, p.l2_m)).reshape(3, 2)


@dataclass(frozen=True)
class TipForce:
    """Translational tip force of seed 000 eq. (8), with the components it could not give.

    ``force_n`` is (fx, fy, fz) in the forceps frame (:data:`R_TOOL_FORCEPS`). A component whose
    lever arms all vanish at this configuration is reported 0.0 with ``valid`` False and named in
    ``singular``: never inf or nan.
    """

    force_n: Vec
    valid: NDArray[np.bool_]
    singular: tuple[str, ...]

    @property
    def fully_valid(self) -> bool:
        return bool(np.all(self.valid))


_AXES = ("fx (along the shaft)", "fy (q2 bending direction)", "fz (q1 bending direction)")


def tip_force(q: Vec, tau_q_ext_nm: Vec, p: ForcepsParams = NOMINAL.forceps) -> TipForce:
    """External translational tip force from the external torques about q1, q2, seed 000 eq. (8).

    Eq. (8) estimates each component separately, as the force along that axis alone that explains
    the two joint torques, (J_a^T)^+ taken one axis at a time: with a_k the k-th row of J_a (the
    torques a unit force along axis k produces), f_k = (a_k . tau) / (a_k . a_k). With J_a of
    :func:`tip_jacobian` this gives the printed terms, e.g. fy = tau_q2 / (l2 cos q2) and, at
    q2 = 0, fz = tau_q1 / ((l1 + l2) cos q1). (The extracted text of eq. (8) has its rows and
    columns shuffled; this form is the one consistent with the virtual work of the 2-DOF link and
    with the experiments of section 4.2, Z from q1 and Y from q2.)

    A component is singular where its lever |a_k| is below ``singular_tolerance_m``: e.g. a force
    along the shaft of a straight forceps produces no joint torque at all.
    """
    J = tip_jacobian(q, p)
    tau = np.asarray(tau_q_ext_nm, dtype=np.float64)[:2]
    force = np.zeros(3)
    valid = np.ones(3, dtype=bool)
    singular: list[str] = []
    for k in range(3):
        a = J[k]
        lever = math.sqrt(float(a @ a))  # np.linalg.norm's own sum, without its Python wrapper
        if lever < p.singular_tolerance_m:
            valid[k] = False
            singular.append(
                f"{_AXES[k]}: lever {lever * 1000:.3f} mm below "
                f"{p.singular_tolerance_m * 1000:.2f} mm at q1 = "
                f"{math.degrees(q[0]):.1f} deg, q2 = {math.degrees(q[1]):.1f} deg"
            )
            continue
        force[k] = float(a @ tau) / lever**2
    return TipForce(force_n=force, valid=valid, singular=tuple(singular))


def tip_force_strict(q: Vec, tau_q_ext_nm: Vec, p: ForcepsParams = NOMINAL.forceps) -> Vec:
    """As :func:`tip_force`, but raises :class:`SingularConfigurationError` on any singular term."""
    f = tip_force(q, tau_q_ext_nm, p)
    if not f.fully_valid:
        raise SingularConfigurationError("eq. (8) is singular here: " + "; ".join(f.singular))
    return f.force_n


def grasp_force(tau_q3_ext_nm: float, p: ForcepsParams = NOMINAL.forceps) -> float:
    """External grasping force, seed 000 eq. (9): f_ext_g = tau_q3_ext / l2, N."""
    return float(tau_q3_ext_nm) / p.l2_m
