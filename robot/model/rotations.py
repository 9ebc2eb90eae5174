"""Rotation helpers, written out in numpy: the same results as :mod:`scipy.spatial.transform` gives
(tested against it), without its per-call overhead (tens of us to 1-2 ms a call on a loaded host),
on the robot's per-tick paths: the forward kinematics' six rotations (:func:`elementary`), the
inverse kinematics' (:func:`rot`, :func:`rot_seq`, :func:`angle_between`) and the tool pose's
orientation (:func:`quat_wxyz`).

(``viser.transforms`` would import the whole viser server, which the pure model must not.)
Quaternions are (w, x, y, z) everywhere in Pneuma.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

Mat3 = NDArray[np.float64]


def rot(axis: str, angle_rad: float) -> Mat3:
    """Right-handed elementary rotation about ``axis`` ('x', 'y' or 'z'), as a 3x3 matrix."""
    return elementary(axis, np.array([angle_rad], dtype=np.float64))[0]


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
    stack = elementary(axes.lower(), np.asarray(angles_rad, dtype=np.float64).reshape(len(axes)))
    out = stack[0]
    for R in stack[1:]:
        out = out @ R
    return out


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
    """Geodesic angle between two rotations, in radians: 2 atan2(|v|, |w|) of the quaternion of
    R_a' R_b (as scipy's ``magnitude``; accurate down to small angles, unlike an arccos of the trace)."""
    w, x, y, z = quat_wxyz(np.asarray(R_a).T @ np.asarray(R_b))
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))
