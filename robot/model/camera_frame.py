"""The endoscope's camera and motion in its picture: pure math, no IO.

A camera pose is a position and the point it looks at, in ``base``; its rotation R_base_cam follows
OpenCV (as viser's cameras do): x is the picture's right, y its down, z the view direction; the
picture's up is the world's +z projected into it.

**Camera-frame motion** (as dVRK's teleoperation maps the master's motion into the endoscope's frame:
right on the screen is right in the picture). The operator page's inputs speak pivot: a nudge or a
rate of (yaw, pitch, depth, roll), where right on the screen is -yaw, up is +pitch and in is +depth
(the base-frame view's convention, ``web/static/keys.js``, ``gamepad.js``). In the endoscope view the
same input is read as a motion of the tool tip in the camera's frame: right = -yaw x D, up =
+pitch x D (D the insertion, so a stick gives the tip the same speed in either view) and in = +depth
along the view direction. That tip motion is taken to base by R_base_cam and to pivot yaw, pitch and
depth by the inverse of the Jacobian of the pivot parametrisation (seed 002 eq. (14), (16):
P_t = P_rcm + R_op [0 D 0]'), at the current pose. Roll is passed through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params.endoscope import ENDOSCOPE, EndoscopeParams
from pneuma.robot.model.pivot import PivotPose
from pneuma.robot.model.rotations import Mat3

Vec = NDArray[np.float64]
WORLD_UP = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class CameraPose:
    """A camera in ``base``: where it is, what it looks at, its vertical field of view."""

    position_m: tuple[float, float, float]
    look_at_m: tuple[float, float, float]
    fov_rad: float

    @property
    def R_base_cam(self) -> Mat3:
        return look_rotation(np.array(self.position_m), np.array(self.look_at_m))

    @property
    def direction(self) -> Vec:
        """The unit view direction."""
        d = np.subtract(self.look_at_m, self.position_m)
        return d / np.linalg.norm(d)


def look_rotation(p_base_cam: Vec, p_base_look_at: Vec, up: tuple[float, ...] = WORLD_UP) -> Mat3:
    """R_base_cam of a camera at ``p_base_cam`` looking at ``p_base_look_at``: columns right, down,
    forward (OpenCV), right = forward x up."""
    z = np.asarray(p_base_look_at, dtype=float) - np.asarray(p_base_cam, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    n = float(np.linalg.norm(x))
    if n < 1e-9:
        raise ValueError("a camera looking straight up or down has no picture up: tilt it off the vertical")
    x = x / n
    return np.column_stack([x, np.cross(z, x), z])


def default_endoscope(p_base_rcm: Vec, params: EndoscopeParams = ENDOSCOPE) -> CameraPose:
    """The scope beside the trocar looking along the zero-pivot insertion axis (+y) at the tool's
    working depth (:class:`~pneuma.robot.model.params.endoscope.EndoscopeParams`)."""
    rcm = np.asarray(p_base_rcm, dtype=float)
    at = rcm + np.array([0.0, params.default_look_depth_m, 0.0])
    pos = rcm + np.asarray(params.default_offset_m, dtype=float)
    return CameraPose(_vec3(pos), _vec3(at), params.default_fov_rad)


def endoscope_violations(pose: CameraPose, p_base_rcm: Vec, params: EndoscopeParams = ENDOSCOPE) -> list[str]:
    """What makes ``pose`` no endoscope pose, each with what is valid; empty when it is one."""
    out = []
    rcm = np.asarray(p_base_rcm, dtype=float)
    far = float(np.linalg.norm(np.subtract(pose.position_m, rcm)))
    if far > params.max_from_rcm_m:
        out.append(
            f"position_m is {1e3 * far:.0f} mm from the RCM at {_mm(rcm)} mm: valid is within "
            f"{1e3 * params.max_from_rcm_m:.0f} mm of it (metres, in base)"
        )
    dist = float(np.linalg.norm(np.subtract(pose.look_at_m, pose.position_m)))
    lo, hi = params.look_distance_range_m
    if not lo <= dist <= hi:
        out.append(
            f"look_at_m is {1e3 * dist:.0f} mm from position_m: valid is {1e3 * lo:.0f} to {1e3 * hi:.0f} mm"
        )
    elif math.asin(min(1.0, abs(float(pose.direction[2])))) > math.pi / 2 - params.min_from_vertical_rad:
        tilt = math.degrees(math.pi / 2 - math.asin(min(1.0, abs(float(pose.direction[2])))))
        out.append(
            f"the view is {tilt:.1f} deg from the vertical: valid is at least "
            f"{math.degrees(params.min_from_vertical_rad):.0f} deg (the picture's up is +z)"
        )
    flo, fhi = params.fov_range_rad
    if not flo <= pose.fov_rad <= fhi:
        out.append(
            f"fov_rad {pose.fov_rad:.3f} ({math.degrees(pose.fov_rad):.1f} deg) outside [{flo:.3f}, "
            f"{fhi:.3f}] rad ({math.degrees(flo):.0f} to {math.degrees(fhi):.0f} deg)"
        )
    return out


def project(pose: CameraPose, p_base_point: Vec) -> tuple[float, float] | None:
    """Where a point appears in the picture: (right, up) on the image plane at unit distance
    (tangents of the angles off the view axis), None behind the camera."""
    p = pose.R_base_cam.T @ (np.asarray(p_base_point, dtype=float) - np.asarray(pose.position_m))
    if p[2] <= 1e-9:
        return None
    return float(p[0] / p[2]), float(-p[1] / p[2])


def pivot_jacobian(pivot: PivotPose) -> Mat3:
    """d P_t / d (yaw, pitch, depth) of P_t = P_rcm + D u, u = Rz(yaw) Rx(pitch) e_y =
    (-sin yaw cos pitch, cos yaw cos pitch, sin pitch) (seed 002 eq. (14), (16)); roll moves no tip."""
    cy, sy = math.cos(pivot.yaw_rad), math.sin(pivot.yaw_rad)
    cp, sp = math.cos(pivot.pitch_rad), math.sin(pivot.pitch_rad)
    d = pivot.depth_m
    return np.array(
        [
            [-d * cy * cp, d * sy * sp, -sy * cp],
            [-d * sy * cp, -d * cy * sp, cy * cp],
            [0.0, d * cp, sp],
        ]
    )


def screen_motion(command: list[float], depth_m: float) -> Vec:
    """A page's pivot-coded input (yaw, pitch, depth[, roll], as a delta or a rate) read as a tip
    motion (right, up, in) in the picture: right = -yaw x D, up = pitch x D, in = depth."""
    return np.array([-command[0] * depth_m, command[1] * depth_m, command[2]])


def pivot_from_screen(motion_right_up_in: Vec, pivot: PivotPose, R_base_cam: Mat3) -> Vec:
    """The (yaw, pitch, depth) delta or rate that moves the tip by ``motion`` (right, up, in) in the
    camera's frame, to first order: J^-1 R_base_cam (right, -up, in)."""
    m = np.asarray(motion_right_up_in, dtype=float)
    v_base = np.asarray(R_base_cam, dtype=float) @ np.array([m[0], -m[1], m[2]])
    return np.asarray(np.linalg.solve(pivot_jacobian(pivot), v_base), dtype=np.float64)


def in_camera_frame(
    command: list[float],
    pivot: PivotPose,
    R_base_cam: Mat3,
    min_depth_m: float,
    limits: list[float] | None = None,
) -> list[float]:
    """A page's input (yaw, pitch, depth, roll) made to act in the camera frame at ``pivot``: read as
    a tip motion in the picture (:func:`screen_motion`), taken to pivot by :func:`pivot_from_screen`.
    The Jacobian is taken at a depth of at least ``min_depth_m`` (at the RCM it is singular, and
    the robot pivots only past its minimum insertion anyway). ``limits``: the most each of the four
    may be; a result past one is scaled down whole, so the tip still moves the way it was asked."""
    at = PivotPose(pivot.yaw_rad, pivot.pitch_rad, max(pivot.depth_m, min_depth_m), pivot.roll_rad)
    ypd = pivot_from_screen(screen_motion(command, at.depth_m), at, R_base_cam)
    out = [float(ypd[0]), float(ypd[1]), float(ypd[2]), float(command[3])]
    if limits is not None:
        k = min([1.0, *(top / abs(v) for v, top in zip(out, limits, strict=True) if abs(v) > top)])
        out = [k * v for v in out]
    return out


def _vec3(v: Vec) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _mm(v: Vec) -> str:
    return "[" + ", ".join(f"{1e3 * float(x):.0f}" for x in v) + "]"
