"""Independent reference formulas for the tests, written from the seed equations, not the code.

Explicit right-handed elementary rotations (cos/sin matrices) and the arm's forward kinematics of
seed 002 eq. (1)-(2): P_t = R0 (R1 [0 L1 0]' + R2 ([0 L2 -l2]' + R3 R4 [0 Lt 0]')),
R_t = R0 R2 R3 R4 R5 with R0 = Rz(q0), R1 = Rx(q1), R2 = Rx(q2), R3 = Ry(q3), R4 = Rx(q4),
R5 = Ry(q5).
"""

from __future__ import annotations

import math

import numpy as np


def Rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Geodesic angle between two rotations, from the trace of Ra' Rb (robust near zero)."""
    M = Ra.T @ Rb
    # angle = atan2(|axis part|, cos part): accurate for small angles too
    s = 0.5 * math.sqrt((M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2)
    c = 0.5 * (np.trace(M) - 1.0)
    return math.atan2(s, c)


def arm_fk(q, L1: float, L2: float, l2: float, Lt: float):
    """(tip, R_tip, wrist, elbow) of seed 002 eq. (1)-(2)."""
    q0, q1, q2, q3, q4, q5 = (float(v) for v in q)
    R0, R1, R2, R3, R4, R5 = Rz(q0), Rx(q1), Rx(q2), Ry(q3), Rx(q4), Ry(q5)
    elbow = R0 @ R1 @ np.array([0.0, L1, 0.0])
    wrist = elbow + R0 @ R2 @ np.array([0.0, L2, -l2])
    tip = R0 @ (
        R1 @ np.array([0.0, L1, 0.0]) + R2 @ (np.array([0.0, L2, -l2]) + R3 @ R4 @ np.array([0.0, Lt, 0.0]))
    )
    return tip, R0 @ R2 @ R3 @ R4 @ R5, wrist, elbow


def central_difference(f, x: float, h: float = 1e-6) -> float:
    """d f / d x at x by the central difference (error O(h^2))."""
    return (f(x + h) - f(x - h)) / (2.0 * h)
