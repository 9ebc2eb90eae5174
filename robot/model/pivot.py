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
from pneuma.robot.model.rotations import Mat3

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
    # R_op = Rz(yaw) Rx(pitch) Ry(roll), eq. (15), in floats (the pivot servo asks 200 times a second)
    cy, sy = math.cos(pivot.yaw_rad), math.sin(pivot.yaw_rad)
    cp, sp = math.cos(pivot.pitch_rad), math.sin(pivot.pitch_rad)
    cr, sr = math.cos(pivot.roll_rad), math.sin(pivot.roll_rad)
    zx = ((cy, -sy * cp, sy * sp), (sy, cy * cp, -cy * sp), (0.0, sp, cp))  # Rz Rx, by rows
    R_op = np.array([[r[0] * cr - r[2] * sr, r[1], r[0] * sr + r[2] * cr] for r in zx])
    D = pivot.depth_m
    p_op = np.array([D * zx[0][1], D * zx[1][1], D * zx[2][1]])  # R_op [0 D 0]'
    return np.asarray(p_base_rcm, dtype=np.float64) + p_op, R_op


def pivot_from_tip(p_base_rcm: Vec, p_base_tip: Vec, R_base_tip: Mat3) -> PivotPose:
    """The pivot pose a measured tip pose corresponds to.

    psi = atan2(-R_t(1,2), R_t(2,2)) eq. (34), theta = asin R_t(3,2) eq. (35) (1-based indices);
    D is the tip's distance along the shaft from the RCM; roll from Ry(roll) = (Rz Rx)' R_t.
    """
    R = np.asarray(R_base_tip, dtype=np.float64).tolist()
    yaw = math.atan2(-R[0][1], R[1][1])
    pitch = math.asin(max(-1.0, min(1.0, R[2][1])))
    # the first row of (Rz Rx)' R: (Rz Rx) e_x = Rz e_x = (cos yaw, sin yaw, 0)
    cy, sy = math.cos(yaw), math.sin(yaw)
    roll = math.atan2(cy * R[0][2] + sy * R[1][2], cy * R[0][0] + sy * R[1][0])
    d = (np.asarray(p_base_tip, dtype=np.float64) - np.asarray(p_base_rcm, dtype=np.float64)).tolist()
    depth = d[0] * R[0][1] + d[1] * R[1][1] + d[2] * R[2][1]
    return PivotPose(yaw, pitch, depth, roll)


def rcm_error_m(p_base_rcm: Vec, p_base_tip: Vec, R_base_tip: Mat3) -> float:
    """Distance of the shaft line (through the tip along its +y axis) from the RCM point."""
    a0, a1, a2 = np.asarray(R_base_tip, dtype=np.float64)[:, 1].tolist()
    rcm, tip = np.asarray(p_base_rcm, dtype=np.float64), np.asarray(p_base_tip, dtype=np.float64)
    d0, d1, d2 = (rcm - tip).tolist()
    # |d x axis| in floats (np.cross costs tens of us a call; the snapshot asks 150 times a second)
    c0, c1, c2 = d1 * a2 - d2 * a1, d2 * a0 - d0 * a2, d0 * a1 - d1 * a0
    return math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)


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


def depth_window_m(limits: PivotParams = NOMINAL.pivot) -> tuple[float, float]:
    """The one depth window of a pivot setpoint: from withdrawn (the tip back at the RCM) to the
    deepest insertion, m. Between its low end and the minimum of ``depth_range_m`` only the
    insertion moves (:func:`limit_pivot`)."""
    return limits.withdrawn_depth_m, limits.depth_range_m[1]


def setpoint_violations(pivot: PivotPose, limits: PivotParams = NOMINAL.pivot) -> list[str]:
    """Which limits a pivot *setpoint* breaks: the yaw, pitch and roll ranges, the cone, and the
    depth window of :func:`depth_window_m` (a setpoint may be shallower than pivoting allows: there
    only the depth moves). Empty when the setpoint is allowed."""
    out = [v for v in pivot_limit_violations(pivot, limits) if not v.startswith("depth")]
    lo, hi = depth_window_m(limits)
    if not lo <= pivot.depth_m <= hi:
        out.append(f"depth {pivot.depth_m * 1000:.1f} mm outside [{lo * 1000:.0f}, {hi * 1000:.0f}] mm")
    return out


@dataclass(frozen=True)
class LimitedPivot:
    """A pivot setpoint brought into the limits, with what was changed (empty: nothing)."""

    position: Vec
    """[yaw, pitch, depth, roll] (rad, rad, m, rad)."""
    notes: tuple[str, ...]

    @property
    def note(self) -> str:
        return "; ".join(self.notes)


def limit_pivot(
    target: Vec | list[float], limits: PivotParams = NOMINAL.pivot, current: Vec | None = None
) -> LimitedPivot:
    """The one pivot limit (robot and console alike): clamp yaw, pitch and roll into their ranges,
    scale yaw and pitch together onto the cone, clamp the depth into :func:`depth_window_m`; and,
    given the ``current`` setpoint, while either is shallower than the minimum pivoting depth
    (``depth_range_m[0]``) only the depth follows: yaw, pitch and roll stay at ``current``'s."""
    out = np.array(target, dtype=float)
    if out.shape != (4,) or not np.all(np.isfinite(out)):
        raise ValueError(f"a pivot setpoint is 4 finite numbers [yaw, pitch, depth, roll], got {target!r}")
    notes = []
    for i, (lo, hi), name in (
        (0, limits.yaw_range_rad, "yaw"),
        (1, limits.pitch_range_rad, "pitch"),
        (3, limits.roll_range_rad, "roll"),
    ):
        if not lo <= out[i] <= hi:
            notes.append(f"{name} {out[i]:.3f} rad clamped to [{lo:.3f}, {hi:.3f}]")
            out[i] = min(max(out[i], lo), hi)
    cone = cone_angle_rad(PivotPose.from_array(out))
    if cone > limits.cone_half_angle_rad:
        # yaw and pitch scaled together onto the cone, by bisection: the cone angle is monotone in
        # the scale, not proportional to it
        lo_k, hi_k = 0.0, 1.0
        for _ in range(40):
            k = 0.5 * (lo_k + hi_k)
            if math.acos(math.cos(k * out[0]) * math.cos(k * out[1])) > limits.cone_half_angle_rad:
                hi_k = k
            else:
                lo_k = k
        out[0] *= lo_k
        out[1] *= lo_k
        notes.append(
            f"shaft {math.degrees(cone):.1f} deg brought inside the "
            f"{math.degrees(limits.cone_half_angle_rad):.0f} deg cone"
        )
    d_lo, d_hi = depth_window_m(limits)
    if not d_lo <= out[2] <= d_hi:
        notes.append(f"depth {out[2] * 1000:.1f} mm clamped to [{d_lo * 1000:.0f}, {d_hi * 1000:.0f}] mm")
        out[2] = min(max(out[2], d_lo), d_hi)
    if current is not None and min(out[2], current[2]) < limits.depth_range_m[0]:
        if not np.allclose(out[[0, 1, 3]], current[[0, 1, 3]], atol=1e-9):
            notes.append(
                f"pivoting needs {limits.depth_range_m[0] * 1000:.0f} mm of insertion: only the depth follows"
            )
        out[[0, 1, 3]] = current[[0, 1, 3]]
    return LimitedPivot(out, tuple(notes))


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
