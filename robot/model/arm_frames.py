"""The arm's forward kinematics (seed 002 eq. (1)-(2)) in scalars, for compiled callers: the plant's
forces on the shaft, the inverse kinematics' candidate scoring and the snapshot's tool pose."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


FRAME_ROWS = 10
"""Rows of :func:`frames_core`'s output: the six joint axes z0..z5, the elbow, the wrist, the tip and
the shaft axis, all in ``base``."""


def frames_core(
    q0: float,
    q1: float,
    q2: float,
    q3: float,
    q4: float,
    q5: float,
    L1: float,
    L2: float,
    l2: float,
    Lt: float,
    out: Vec,
) -> None:
    """:func:`forward` (seed 002 eq. (1)-(2)) in scalars, into ``out`` (``FRAME_ROWS`` x 3): rows
    0-5 the axis each joint turns about (the columns of :func:`point_jacobian`), 6 the elbow,
    7 the wrist, 8 the tip, 9 the shaft axis (the tip frame's +y). q5 turns the tool about its
    own shaft: it moves none of these. Compiled by the plant for the forces on the shaft.
    """
    c0, s0 = math.cos(q0), math.sin(q0)
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c3, s3 = math.cos(q3), math.sin(q3)
    c4, s4 = math.cos(q4), math.sin(q4)
    _ = q5
    # R0 = Rz(q0); R02 = R0 Rx(q2); R023 = R02 Ry(q3); R_w = R023 Rx(q4), by columns
    r0x = (c0, s0, 0.0)
    r0y = (-s0, c0, 0.0)
    a_y = (r0y[0] * c2, r0y[1] * c2, s2)  # R02 e_y
    a_z = (-r0y[0] * s2, -r0y[1] * s2, c2)  # R02 e_z
    b_x = (r0x[0] * c3 - a_z[0] * s3, r0x[1] * c3 - a_z[1] * s3, -a_z[2] * s3)  # R023 e_x
    b_z = (r0x[0] * s3 + a_z[0] * c3, r0x[1] * s3 + a_z[1] * c3, a_z[2] * c3)  # R023 e_z
    w_y = (a_y[0] * c4 + b_z[0] * s4, a_y[1] * c4 + b_z[1] * s4, a_y[2] * c4 + b_z[2] * s4)  # R_w e_y
    elbow = (r0y[0] * L1 * c1, r0y[1] * L1 * c1, L1 * s1)  # R0 R1 [0 L1 0]'
    wrist = (
        elbow[0] + L2 * a_y[0] - l2 * a_z[0],
        elbow[1] + L2 * a_y[1] - l2 * a_z[1],
        elbow[2] + L2 * a_y[2] - l2 * a_z[2],
    )
    rows = (
        (0.0, 0.0, 1.0),
        r0x,
        r0x,
        a_y,
        b_x,
        w_y,
        elbow,
        wrist,
        (wrist[0] + Lt * w_y[0], wrist[1] + Lt * w_y[1], wrist[2] + Lt * w_y[2]),
        w_y,
    )
    for i in range(FRAME_ROWS):
        for k in range(3):
            out[i, k] = rows[i][k]


def tip_rotation_core(frames: Vec, q5: float, out: Vec) -> None:
    """R_t = R_w R5 of eq. (2) into ``out`` (3 x 3), from :func:`frames_core`'s output: R_w's x axis
    is row 4 (J4 turns about it), its y axis row 5, its z axis their cross product; R5 = Ry(q5)."""
    x, y = frames[4], frames[5]
    z0, z1, z2 = x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]
    c5, s5 = math.cos(q5), math.sin(q5)
    for i, zi in ((0, z0), (1, z1), (2, z2)):
        out[i, 0] = c5 * x[i] - s5 * zi
        out[i, 1] = y[i]
        out[i, 2] = s5 * x[i] + c5 * zi


def tip_pose_core(
    q: Vec, L1: float, L2: float, l2: float, Lt: float, frames: Vec, p_out: Vec, R_out: Vec
) -> None:
    """The tip's position (``p_out``) and orientation (``R_out``) of eq. (1)-(2) for joints ``q``."""
    frames_core(q[0], q[1], q[2], q[3], q[4], q[5], L1, L2, l2, Lt, frames)
    for k in range(3):
        p_out[k] = frames[8, k]
    tip_rotation_core(frames, q[5], R_out)
