"""The arm's inverse kinematics (seed 002 eq. (3)-(10)) in scalars: the statement
:func:`pneuma.robot.model.arm.inverse` runs, and the one the pivot servo compiles
(:mod:`pneuma.robot.control.ik_kernel`), so both give the same joints.

Plain floats, ``math`` and element access on float arrays only. The functions call one another and
:func:`pneuma.robot.model.arm_frames.frames_core` by their module-level names: a compiled caller
binds those names to their compiled forms.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.arm_frames import frames_core, tip_rotation_core

Vec = NDArray[np.float64]

IK_POSITION_TOLERANCE_M = 1e-6
"""A solution whose tip misses the target by more than this is not a solution (1 um: far below the
2 um encoder resolution of the system, far above the solver's round-off)."""
IK_ORIENTATION_TOLERANCE_RAD = 1e-6
WRIST_SINGULAR_SIN = 1e-6
"""|sin q4| below this: the shaft is parallel to the forearm and q3, q5 are not separable."""
LIMIT_SLACK_RAD = 1e-12
"""A joint this far past its limit (round-off) is still within it."""

IK_VALID, IK_INVALID, IK_NEEDS_FIT = 0, 1, 2
"""What :func:`ik_core` found: a solution within the limits that reaches the tip; only candidates
that do not (the best written out); no closed-form J1-J2 branch reaching the wrist point (the caller
fits one, eq. (6), and calls again with it)."""


def wrap_core(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def planar_closed_form_core(
    y: float, z: float, L1: float, L2: float, l2: float
) -> tuple[float, float, float, float]:
    """Both elbow branches (q1, q2, q1', q2') of the J1-J2 plane problem, eq. (6), by the law of
    cosines (the elbow angle rel = (q2 - gamma) - q1 positive, then negative)."""
    L2e = math.hypot(L2, l2)
    gamma = math.atan2(l2, L2)  # forearm vector [L2, -l2] sits gamma below the q2 direction
    c = (y * y + z * z - L1 * L1 - L2e * L2e) / (2.0 * L1 * L2e)
    rel = math.acos(min(1.0, max(-1.0, c)))
    base = math.atan2(z, y)
    q1a = base - math.atan2(L2e * math.sin(rel), L1 + L2e * math.cos(rel))
    q1b = base - math.atan2(L2e * math.sin(-rel), L1 + L2e * math.cos(-rel))
    return q1a, q1a + rel + gamma, q1b, q1b - rel + gamma


def planar_residual_core(
    q1: float, q2: float, y: float, z: float, L1: float, L2: float, l2: float
) -> tuple[float, float]:
    """E_ref of seed 002 eq. (6): the wrist's in-plane position error for (q1, q2)."""
    return (
        L1 * math.cos(q1) + L2 * math.cos(q2) + l2 * math.sin(q2) - y,
        L1 * math.sin(q1) + L2 * math.sin(q2) - l2 * math.cos(q2) - z,
    )


def wrist_solutions_core(q0: float, q2: float, R: Vec, q3_seed: float, out: Vec) -> int:
    """q3, q4, q5 (rows of ``out``, 2 x 3) from R_w = Rx(q2)' Rz(q0)' R_t = Ry(q3) Rx(q4) Ry(q5),
    eq. (7)-(10); returns how many (both wrist branches; one at the singularity, shaft parallel to
    the forearm, where q3 keeps its seed). Eq. (7) up to the sign convention of R5; q4 eq. (9)-(10)."""
    c0, s0, c2, s2 = math.cos(q0), math.sin(q0), math.cos(q2), math.sin(q2)
    Rw = np.empty((3, 3))
    for j in range(3):  # eq. (8), by columns
        a0 = c0 * R[0, j] + s0 * R[1, j]  # Rz(q0)' R
        a1 = -s0 * R[0, j] + c0 * R[1, j]
        a2 = R[2, j]
        Rw[0, j] = a0
        Rw[1, j] = c2 * a1 + s2 * a2  # Rx(q2)' (...)
        Rw[2, j] = -s2 * a1 + c2 * a2
    if math.hypot(Rw[0, 1], Rw[2, 1]) < WRIST_SINGULAR_SIN:
        q4 = 0.0 if Rw[1, 1] > 0 else math.pi
        c3, s3 = math.cos(q3_seed), math.sin(q3_seed)
        # Rx(q4)' Ry(q3)' R_w = Ry(q5): its first row
        out[0, 0], out[0, 1] = q3_seed, q4
        out[0, 2] = math.atan2(c3 * Rw[0, 2] - s3 * Rw[2, 2], c3 * Rw[0, 0] - s3 * Rw[2, 0])
        return 1
    for k in range(2):
        sign = 1.0 - 2.0 * k
        q3 = math.atan2(sign * Rw[0, 1], sign * Rw[2, 1])
        # eq. (10): p_t = Ry(q3)' R_w [0 1 0]'; eq. (9): q4 = atan2(p_t,z, p_t,y)
        out[k, 0] = q3
        out[k, 1] = math.atan2(math.sin(q3) * Rw[0, 1] + math.cos(q3) * Rw[2, 1], Rw[1, 1])
        out[k, 2] = math.atan2(sign * Rw[1, 0], -sign * Rw[1, 2])  # eq. (7)
    return 2


def orientation_error_core(frames: Vec, q5: float, R: Vec) -> float:
    """Angle between the tip frame of ``frames`` (:func:`frames_core`) turned by q5 and the rotation
    ``R``, rad: 2 asin(|R_t - R|_F / (2 sqrt 2)), accurate at small angles."""
    R_t = np.empty((3, 3))
    tip_rotation_core(frames, q5, R_t)
    f2 = 0.0
    for i in range(3):
        for j in range(3):
            f2 += (R_t[i, j] - R[i, j]) ** 2
    return 2.0 * math.asin(min(1.0, math.sqrt(f2) / (2.0 * math.sqrt(2.0))))


def ik_core(
    p: Vec,
    R: Vec,
    L1: float,
    L2: float,
    l2: float,
    Lt: float,
    lo: Vec,
    hi: Vec,
    seed: Vec,
    planar: Vec,
    fitted: bool,
    frames: Vec,
    out: Vec,
) -> tuple[int, float, float, float, float]:
    """Seed 002 eq. (3)-(10) for the tip at ``p`` with orientation ``R``: the wrist point eq. (3);
    q0 eq. (4) (atan2(-x_w, y_w) for the right-handed R0 used here; on the yaw axis it keeps its
    seed); the J1-J2 plane problem eq. (5)-(6) in closed form for both elbow branches, each clipped
    into the limits (a branch past a limit by round-off stays), those reaching the wrist point kept;
    the wrist eq. (7)-(10) for each. Of the candidates the one within the limits reaching the tip
    nearest to ``seed`` wins, otherwise the one missing the tip least; it goes to ``out``.

    ``planar`` (2 x 2): the clipped closed-form branches are written there; with ``fitted`` its
    first row is taken instead as the one J1-J2 solution (the caller's fit of eq. (6)).
    ``frames``: scratch for :func:`frames_core`. Returns (IK_VALID / IK_INVALID / IK_NEEDS_FIT,
    the tip's miss in m, the orientation's in rad, and y, z of eq. (5))."""
    pw0 = p[0] - R[0, 1] * Lt  # eq. (3)
    pw1 = p[1] - R[1, 1] * Lt
    pw2 = p[2] - R[2, 1] * Lt
    q0 = math.atan2(-pw0, pw1) if math.hypot(pw0, pw1) > 1e-9 else seed[0]  # eq. (4)
    y = -math.sin(q0) * pw0 + math.cos(q0) * pw1  # eq. (5): Rz(q0)' p_w
    z = pw2
    n = 1
    if not fitted:
        b = planar_closed_form_core(y, z, L1, L2, l2)
        n = 0
        for k in range(2):
            q1 = min(max(wrap_core(b[2 * k]), lo[1]), hi[1])
            q2 = min(max(wrap_core(b[2 * k + 1]), lo[2]), hi[2])
            e = planar_residual_core(q1, q2, y, z, L1, L2, l2)
            planar[k, 0], planar[k, 1] = q1, q2
            if abs(e[0]) <= IK_POSITION_TOLERANCE_M and abs(e[1]) <= IK_POSITION_TOLERANCE_M:
                planar[n, 0], planar[n, 1] = q1, q2  # the exact ones first
                n += 1
        if n == 0:
            return IK_NEEDS_FIT, math.inf, math.inf, y, z
    wrist = np.empty((2, 3))
    best_rank, best_key = 2, math.inf
    for k in range(n):
        q1, q2 = planar[k, 0], planar[k, 1]
        for w in range(wrist_solutions_core(q0, q2, R, seed[3], wrist)):
            q = (q0, q1, q2, wrist[w, 0], wrist[w, 1], wrist[w, 2])
            frames_core(q[0], q[1], q[2], q[3], q[4], q[5], L1, L2, l2, Lt, frames)  # the tip alone
            err = math.sqrt(
                (frames[8, 0] - p[0]) ** 2 + (frames[8, 1] - p[1]) ** 2 + (frames[8, 2] - p[2]) ** 2
            )
            inside = True
            d2 = 0.0
            for i in range(6):
                if q[i] < lo[i] - LIMIT_SLACK_RAD or q[i] > hi[i] + LIMIT_SLACK_RAD:
                    inside = False
                d2 += (q[i] - seed[i]) ** 2
            # valid solutions first, nearest the seed; otherwise the smallest miss
            rank, key = (0, math.sqrt(d2)) if inside and err <= IK_POSITION_TOLERANCE_M else (1, err)
            if rank < best_rank or (rank == best_rank and key < best_key):
                best_rank, best_key = rank, key
                for i in range(6):
                    out[i] = q[i]
    frames_core(out[0], out[1], out[2], out[3], out[4], out[5], L1, L2, l2, Lt, frames)
    err = math.sqrt((frames[8, 0] - p[0]) ** 2 + (frames[8, 1] - p[1]) ** 2 + (frames[8, 2] - p[2]) ** 2)
    return (IK_VALID if best_rank == 0 else IK_INVALID), err, orientation_error_core(frames, out[5], R), y, z
