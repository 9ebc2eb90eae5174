"""Rotation helpers over the project's one rotation library, :mod:`scipy.spatial.transform`.

(``viser.transforms`` would import the whole viser server, which the pure model must not.)
Quaternions are (w, x, y, z) everywhere in Pneuma. The two helpers on the robot's publishing path,
:func:`elementary` (the forward kinematics' six rotations) and :func:`quat_wxyz` (the tool pose's
orientation), are written out in numpy: the same results as scipy's (tested against it), without
its per-call overhead (1-2 ms a call on a loaded host, at 150 Hz).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

Mat3 = NDArray[np.float64]


def rot(axis: str, angle_rad: float) -> Mat3:
    """Right-handed elementary rotation about ``axis`` ('x', 'y' or 'z'), as a 3x3 matrix."""
    return np.asarray(Rotation.from_euler(axis, angle_rad).as_matrix(), dtype=np.float64)


_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


_ELEMENTARY_SLOTS = {
    # axis -> the (row, col) of 1, cos, cos, -sin, +sin in its right-handed elementary rotation
    "x": ((0, 0), (1, 1), (2, 2), (1, 2), (2, 1)),
    "y": ((1, 1), (0, 0), (2, 2), (2, 0), (0, 2)),
    "z": ((2, 2), (0, 0), (1, 1), (0, 1), (1, 0)),
}


@functools.cache
def _elementary_index(axes: str) -> tuple[NDArray[np.intp], ...]:
    """Flat indices into an (n, 3, 3) stack of where the 1, cos, cos, -sin and +sin go."""
    slots = [_ELEMENTARY_SLOTS[a] for a in axes]
    return tuple(
        np.array([9 * i + 3 * r + c for i, s in enumerate(slots) for r, c in [s[k]]]) for k in range(5)
    )


def elementary(axes: str, angles_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stack of elementary rotations, one per character of ``axes``: shape (len(axes), 3, 3).

    Built at once from the angles' cosines and sines (the arm's forward kinematics needs six per
    evaluation)."""
    one, c1, c2, ms, ps = _elementary_index(axes)
    a = np.asarray(angles_rad, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    flat = np.zeros(9 * len(axes))
    flat[one] = 1.0
    flat[c1] = c
    flat[c2] = c
    flat[ms] = -s
    flat[ps] = s
    return flat.reshape(len(axes), 3, 3)


def rot_seq(axes: str, angles_rad: NDArray[np.float64] | list[float]) -> Mat3:
    """Intrinsic rotation sequence, e.g. ``rot_seq("ZXY", [a, b, c]) = Rz(a) Rx(b) Ry(c)``."""
    return np.asarray(Rotation.from_euler(axes.upper(), angles_rad).as_matrix(), dtype=np.float64)


def quat_wxyz(R: Mat3) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of a rotation matrix, as scipy's ``from_matrix`` gives it: from
    the largest of the trace and the diagonal (Shepperd's method), that component positive."""
    m = np.asarray(R, dtype=np.float64)
    d = (m[0, 0], m[1, 1], m[2, 2])
    tr = d[0] + d[1] + d[2]
    i = int(np.argmax((d[0], d[1], d[2], tr)))
    if i == 3:
        q = np.array([1.0 + tr, m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        q = np.empty(4)
        q[1 + i] = 1.0 - tr + 2.0 * d[i]
        q[1 + j] = m[j, i] + m[i, j]
        q[1 + k] = m[k, i] + m[i, k]
        q[0] = m[k, j] - m[j, k]
    return q / np.linalg.norm(q)


def angle_between(R_a: Mat3, R_b: Mat3) -> float:
    """Geodesic angle between two rotations, in radians."""
    return float(Rotation.from_matrix(R_a.T @ R_b).magnitude())
