"""Rotation helpers over the project's one rotation library, :mod:`scipy.spatial.transform`.

(``viser.transforms`` would import the whole viser server, which the pure model must not.)
Quaternions are (w, x, y, z) everywhere in Pneuma.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

Mat3 = NDArray[np.float64]


def rot(axis: str, angle_rad: float) -> Mat3:
    """Right-handed elementary rotation about ``axis`` ('x', 'y' or 'z'), as a 3x3 matrix."""
    return np.asarray(Rotation.from_euler(axis, angle_rad).as_matrix(), dtype=np.float64)


_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def elementary(axes: str, angles_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stack of elementary rotations, one per character of ``axes``: shape (len(axes), 3, 3).

    One library call for all of them (the arm's forward kinematics needs six per evaluation).
    """
    rotvecs = np.zeros((len(axes), 3))
    rotvecs[np.arange(len(axes)), [_AXIS_INDEX[a] for a in axes]] = angles_rad
    return np.asarray(Rotation.from_rotvec(rotvecs).as_matrix(), dtype=np.float64)


def rot_seq(axes: str, angles_rad: NDArray[np.float64] | list[float]) -> Mat3:
    """Intrinsic rotation sequence, e.g. ``rot_seq("ZXY", [a, b, c]) = Rz(a) Rx(b) Ry(c)``."""
    return np.asarray(Rotation.from_euler(axes.upper(), angles_rad).as_matrix(), dtype=np.float64)


def quat_wxyz(R: Mat3) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    return np.asarray(Rotation.from_matrix(R).as_quat(scalar_first=True), dtype=np.float64)


def angle_between(R_a: Mat3, R_b: Mat3) -> float:
    """Geodesic angle between two rotations, in radians."""
    return float(Rotation.from_matrix(R_a.T @ R_b).magnitude())
