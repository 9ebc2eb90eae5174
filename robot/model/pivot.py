"""Virtual remote-centre-of-motion kinematics (seed 002 section 2.3, eq. (14)-(17), (34)-(35)).

A pivot pose is (yaw psi, pitch theta, insertion depth D, roll) about a registered RCM point given in
``base``. The tool orientation is R_op = Rz(psi) Rx(theta) Ry(roll): eq. (15) composes the three
elementary rotations, and this order is the one under which psi and theta read back from R_t by
eq. (34)-(35) are the commanded ones for any roll. With all four zero the shaft lies along +y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model import arm as arm_model
from pneuma.robot.model.params import NOMINAL, PivotParams, RobotParams
from pneuma.robot.model.rotations import Mat3, rot_seq

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class PivotPose:
    """A pivot pose about the RCM: angles in rad, depth in m."""

    yaw_rad: float
    pitch_rad: float
    depth_m: float
    roll_rad: float = 0.0

    def as_array(self) -> Vec:
        return np.array([self.yaw_rad, self.pitch_rad, self.depth_m, self.roll_rad])

    @staticmethod
    def from_array(a: Vec | list[float] | tuple[float, ...]) -> PivotPose:
        v = [float(x) for x in a]
        if len(v) != 4:
            raise ValueError(f"a pivot pose is [yaw, pitch, depth, roll], got {len(v)} numbers")
        return PivotPose(v[0], v[1], v[2], v[3])


def tip_pose(p_base_rcm: Vec, pivot: PivotPose) -> tuple[Vec, Mat3]:
    """Tip position and orientation for a pivot pose: eq. (14) P_op = R_op [0 D 0]',
    eq. (16) P_t = P_op + P_rcm, eq. (17) R_t = R_op."""
    R_op = rot_seq("ZXY", [pivot.yaw_rad, pivot.pitch_rad, pivot.roll_rad])
    p_op = R_op @ np.array([0.0, pivot.depth_m, 0.0])
    return np.asarray(p_base_rcm, dtype=np.float64) + p_op, R_op


def pivot_from_tip(p_base_rcm: Vec, p_base_tip: Vec, R_base_tip: Mat3) -> PivotPose:
    """The pivot pose a measured tip pose corresponds to.

    psi = atan2(-R_t(1,2), R_t(2,2)) eq. (34), theta = asin R_t(3,2) eq. (35) (1-based indices);
    D is the tip's distance along the shaft from the RCM; roll from Ry(roll) = (Rz Rx)' R_t.
    """
    R = np.asarray(R_base_tip, dtype=np.float64)
    yaw = math.atan2(-R[0, 1], R[1, 1])
    pitch = math.asin(max(-1.0, min(1.0, R[2, 1])))
    M = rot_seq("ZX", [yaw, pitch]).T @ R
    roll = math.atan2(M[0, 2], M[0, 0])
    depth = float(np.dot(np.asarray(p_base_tip) - np.asarray(p_base_rcm), R[:, 1]))
    return PivotPose(yaw, pitch, depth, roll)


def rcm_error_m(p_base_rcm: Vec, p_base_tip: Vec, R_base_tip: Mat3) -> float:
    """Distance of the shaft line (through the tip along its +y axis) from the RCM point."""
    axis = np.asarray(R_base_tip)[:, 1]
    d = np.asarray(p_base_rcm, dtype=np.float64) - np.asarray(p_base_tip, dtype=np.float64)
    return float(np.linalg.norm(np.cross(d, axis)))


def default_rcm(params: RobotParams = NOMINAL) -> Vec:
    """A typical trocar point: where the shaft of the arm's nominal pivot pose enters, in ``base``."""
    pose = arm_model.forward(params.pivot.nominal_joints_rad, params.arm)
    return pose.p_base_tip - params.pivot.nominal_depth_m * arm_model.shaft_axis(pose.R_base_tip)


def pivot_limit_violations(pivot: PivotPose, limits: PivotParams = NOMINAL.pivot) -> list[str]:
    """Which pivot limits a pose breaks, each with the valid range; empty when it is allowed."""
    out = []
    checks = (
        ("yaw", pivot.yaw_rad, limits.yaw_range_rad, True),
        ("pitch", pivot.pitch_rad, limits.pitch_range_rad, True),
        ("depth", pivot.depth_m, limits.depth_range_m, False),
        ("roll", pivot.roll_rad, limits.roll_range_rad, True),
    )
    for name, v, (lo, hi), angle in checks:
        if not (lo <= v <= hi):
            if angle:
                out.append(
                    f"{name} {math.degrees(v):.2f} deg outside [{math.degrees(lo):.1f}, "
                    f"{math.degrees(hi):.1f}] deg"
                )
            else:
                out.append(f"{name} {v * 1000:.1f} mm outside [{lo * 1000:.0f}, {hi * 1000:.0f}] mm")
    cone = cone_angle_rad(pivot)
    if cone > limits.cone_half_angle_rad:
        out.append(
            f"shaft {math.degrees(cone):.1f} deg from the pivot axis, beyond the "
            f"{math.degrees(limits.cone_half_angle_rad):.1f} deg cone"
        )
    return out


def cone_angle_rad(pivot: PivotPose) -> float:
    """Angle between the shaft and the zero-pivot axis (+y): acos(cos(yaw) cos(pitch))."""
    return math.acos(max(-1.0, min(1.0, math.cos(pivot.yaw_rad) * math.cos(pivot.pitch_rad))))


@dataclass(frozen=True)
class PivotSolution:
    pivot: PivotPose
    ik: arm_model.IKResult
    p_base_tip: Vec
    R_base_tip: Mat3

    @property
    def reachable(self) -> bool:
        return self.ik.reachable and not self.violations

    @property
    def violations(self) -> list[str]:
        return pivot_limit_violations(self.pivot)

    @property
    def reason(self) -> str:
        return "; ".join([*self.violations, *([self.ik.reason] if self.ik.reason else [])])


def solve(
    p_base_rcm: Vec, pivot: PivotPose, params: RobotParams = NOMINAL, q_seed: Vec | None = None
) -> PivotSolution:
    """Arm joints for a pivot pose about the RCM: eq. (14)-(17), then the inverse kinematics."""
    p_tip, R_tip = tip_pose(p_base_rcm, pivot)
    ik = arm_model.inverse(p_tip, R_tip, params.arm, q_seed=q_seed)
    return PivotSolution(pivot=pivot, ik=ik, p_base_tip=p_tip, R_base_tip=R_tip)
