"""The numpy forms of the rotation helpers give what scipy gives (they replace it on the robot's
publishing path): elementary rotations for every axis order, quaternions for random rotations and
for the half-turns where the largest component changes."""

from __future__ import annotations

import numpy as np
from pneuma.robot.model import rotations as r
from scipy.spatial.transform import Rotation

AXIS = {"x": 0, "y": 1, "z": 2}


def test_elementary_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    for axes in ("zxxyxy", "xyz", "zzz", "y"):
        for _ in range(200):
            angles = rng.uniform(-4.0, 4.0, len(axes))
            rotvecs = np.zeros((len(axes), 3))
            rotvecs[np.arange(len(axes)), [AXIS[a] for a in axes]] = angles
            np.testing.assert_allclose(
                r.elementary(axes, angles), Rotation.from_rotvec(rotvecs).as_matrix(), atol=1e-14
            )


def test_quaternion_matches_scipy_sign_included() -> None:
    half_turns = [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    for R in [*Rotation.random(2000, random_state=1).as_matrix(), np.eye(3), *half_turns]:
        q = r.quat_wxyz(R)
        np.testing.assert_allclose(q, Rotation.from_matrix(R).as_quat(scalar_first=True), atol=1e-14)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-15


def test_rot_and_rot_seq_match_scipy() -> None:
    """The inverse kinematics' rotations (rot, and rot_seq of the pivot pose): intrinsic sequences."""
    rng = np.random.default_rng(2)
    for axis in "xyz":
        for a in rng.uniform(-4.0, 4.0, 50):
            np.testing.assert_allclose(r.rot(axis, a), Rotation.from_euler(axis, a).as_matrix(), atol=1e-14)
    for axes in ("ZXY", "ZX", "X", "XYZ"):
        for _ in range(200):
            angles = rng.uniform(-4.0, 4.0, len(axes))
            expected = Rotation.from_euler(axes, angles).as_matrix()
            np.testing.assert_allclose(r.rot_seq(axes, angles), expected, atol=1e-14)
            np.testing.assert_allclose(r.rot_seq(axes, list(angles)), expected, atol=1e-14)


def test_angle_between_matches_scipy_down_to_small_angles() -> None:
    rots = Rotation.random(500, random_state=4)
    for i in range(0, 500, 2):
        a, b = rots[i].as_matrix(), rots[i + 1].as_matrix()
        assert abs(r.angle_between(a, b) - (rots[i].inv() * rots[i + 1]).magnitude()) < 1e-12
    for angle in (1e-9, 1e-6, 0.5, np.pi - 1e-6):
        a = rots[0].as_matrix()
        b = a @ Rotation.from_rotvec([0.0, angle, 0.0]).as_matrix()
        assert abs(r.angle_between(a, b) - angle) < 1e-12
