"""Kinematics and force maps of the grasping master-slave (seed 001 sections 3-4).

Master: the bellows slider-lever handle; slave: the slider-crank gripper of a laparoscopic grasper.
SI units throughout (the paper writes millimetres).
"""

from __future__ import annotations

import math

from pneuma.robot.errors import ModelError
from pneuma.robot.model.params import NOMINAL, GrasperParams, MasterHandleParams, SlaveGripperParams


# ------------------------------------------------------------------------------------------ master
def handle_angle(x_m_m: float, p: MasterHandleParams = NOMINAL.grasper.master) -> float:
    """Handle angle phi_m from the bellows displacement x_m, seed 001 eq. (1):
    tan phi_m = (x_o + x_m) / L."""
    return math.atan((p.x_o_m + x_m_m) / p.L_m)


def bellows_displacement(phi_m_rad: float, p: MasterHandleParams = NOMINAL.grasper.master) -> float:
    """Inverse of eq. (1): x_m = L tan phi_m - x_o."""
    return p.L_m * math.tan(phi_m_rad) - p.x_o_m


def J_m(x_m_m: float, p: MasterHandleParams = NOMINAL.grasper.master) -> float:
    """dx_m/dphi_m of seed 001 eq. (2): (1 + (x_o + x_m)^2 / L^2) L, metres per radian."""
    return (1.0 + (p.x_o_m + x_m_m) ** 2 / p.L_m**2) * p.L_m


def handle_torque(x_m_m: float, F_b_n: float, p: MasterHandleParams = NOMINAL.grasper.master) -> float:
    """Handle torque from the bellows force, seed 001 eq. (2): tau_m = J_m F_b, N m."""
    return J_m(x_m_m, p) * F_b_n


def bellows_force_for_torque(
    x_m_m: float, tau_m_nm: float, p: MasterHandleParams = NOMINAL.grasper.master
) -> float:
    """Bellows force that displays ``tau_m_nm`` on the handle (eq. (2) solved for F_b), N."""
    return tau_m_nm / J_m(x_m_m, p)


def bellows_area_m2(p: MasterHandleParams = NOMINAL.grasper.master) -> float:
    """Effective area of the bellows from its inner diameter (seed 001 section 3)."""
    return math.pi * p.bellows_diameter_m**2 / 4.0


# ------------------------------------------------------------------------------------------- slave
def piston_position(phi_s_rad: float, p: SlaveGripperParams = NOMINAL.grasper.slave) -> float:
    """Piston displacement from the gripper opening, seed 001 eq. (3): x_s = r sin(phi_max - phi_s)."""
    return p.r_m * math.sin(p.phi_max_rad - phi_s_rad)


def gripper_angle(x_s_m: float, p: SlaveGripperParams = NOMINAL.grasper.slave) -> float:
    """Inverse of eq. (3): phi_s = phi_max - asin(x_s / r). Raises outside |x_s| <= r."""
    if abs(x_s_m) > p.r_m:
        raise ModelError(
            f"piston position {x_s_m * 1000:.3f} mm is beyond the crank radius "
            f"{p.r_m * 1000:.2f} mm; valid: |x_s| <= r"
        )
    return p.phi_max_rad - math.asin(x_s_m / p.r_m)


def J_s(x_s_m: float, p: SlaveGripperParams = NOMINAL.grasper.slave) -> float:
    """Jacobian of the gripping mechanism, seed 001 eq. (4): J_s = sqrt(r^2 - x_s^2), metres.

    Singular (zero) at x_s = +/- r, where the crank is straight; raises beyond it.
    """
    if abs(x_s_m) > p.r_m:
        raise ModelError(
            f"piston position {x_s_m * 1000:.3f} mm is beyond the crank radius "
            f"{p.r_m * 1000:.2f} mm; valid: |x_s| <= r"
        )
    return math.sqrt(p.r_m**2 - x_s_m**2)


def grip_torque(x_s_m: float, f_n: float, p: SlaveGripperParams = NOMINAL.grasper.slave) -> float:
    """Gripping torque from the cylinder force, seed 001 eq. (4): tau_s = J_s f, N m."""
    return J_s(x_s_m, p) * f_n


def slave_reference(x_m_m: float, p: GrasperParams = NOMINAL.grasper) -> float:
    """Slave piston reference from the master bellows, seed 001 eq. (13): x_sr = alpha x_m."""
    return p.alpha_1 * x_m_m
