"""Yaw inertia estimation from step responses (seed 002 section 4.1, eq. (25)-(32)).

A step of q0 under fixed PD gains answers as the second-order system of eq. (25); its natural
frequency gives the inertia, I = K_pp / omega_n^2 (eq. (27) read backwards), and its damping the
viscosity, B = 2 zeta sqrt(I K_pp) - K_pd (eq. (28)). Inertias measured over a sweep of poses fit
the seven parameters of eq. (26) (Table 2) by linear least squares.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control.arm import YawInertiaModel
from pneuma.robot.model import arm as am
from scipy.optimize import least_squares

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class StepResponse:
    """Second-order fit of a step response: eq. (29) with dead time T_d."""

    omega_n_rad_s: float
    zeta: float
    dead_time_s: float
    peak_time_s: float
    """T_p of eq. (30) (nan without overshoot)."""
    settling_time_s: float
    """T_s, 5 % band."""
    residual_rms: float


def second_order_step(t: F64, omega_n: float, zeta: float, t_d: float) -> F64:
    """Unit step response of omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2) delayed by t_d."""
    tau = np.clip(t - t_d, 0.0, None)
    if zeta < 1.0:
        wd = omega_n * math.sqrt(1.0 - zeta * zeta)
        phi = math.acos(zeta)
        y = 1.0 - np.exp(-zeta * omega_n * tau) * np.sin(wd * tau + phi) / math.sqrt(1.0 - zeta * zeta)
    else:
        # critically damped or overdamped: two real poles (coincident at zeta = 1)
        z = max(zeta, 1.0 + 1e-9)
        s1 = -omega_n * (z - math.sqrt(z * z - 1.0))
        s2 = -omega_n * (z + math.sqrt(z * z - 1.0))
        y = 1.0 + (s2 * np.exp(s1 * tau) - s1 * np.exp(s2 * tau)) / (s1 - s2)
    return np.where(t >= t_d, y, 0.0)


def fit_step(t_s: F64, y: F64, step: float) -> StepResponse:
    """Fit eq. (29)'s second-order response (with dead time) to a measured step ``y(t)`` of
    height ``step``, starting at t = 0 from y = 0."""
    yn = np.asarray(y) / step

    def resid(x: F64) -> F64:
        return second_order_step(t_s, x[0], x[1], x[2]) - yn

    best = None
    for wn0 in (5.0, 12.0, 25.0):
        for z0 in (0.3, 0.7, 1.2):
            sol = least_squares(resid, [wn0, z0, 0.005], bounds=([0.5, 0.02, 0.0], [200.0, 5.0, 0.1]))
            if best is None or sol.cost < best.cost:
                best = sol
    assert best is not None
    wn, zeta, td = (float(v) for v in best.x)
    over = yn.max() > 1.0 + 1e-3
    tp = float(t_s[int(np.argmax(yn))]) if over else math.nan
    outside = np.nonzero(np.abs(yn - 1.0) > 0.05)[0]
    ts = float(t_s[outside[-1]]) if outside.size else 0.0
    return StepResponse(wn, zeta, td, tp, ts, float(np.sqrt(np.mean(best.fun**2))))


def inertia_from_response(r: StepResponse, Kpp: float, Kpd: float) -> tuple[float, float]:
    """(I, B) from a fixed-gain response: I = K_pp / omega_n^2, B = 2 zeta sqrt(I K_pp) - K_pd."""
    inertia = Kpp / r.omega_n_rad_s**2
    return inertia, 2.0 * r.zeta * math.sqrt(inertia * Kpp) - Kpd


def fit_inertia_model(
    poses_rad: list[tuple[float, float]], inertias: list[float], bs: list[float]
) -> YawInertiaModel:
    """Least-squares fit of eq. (26)'s seven parameters to inertias measured at (q1, q2) poses."""
    Phi = np.array([am.yaw_inertia_regressor(q1, q2) for q1, q2 in poses_rad])
    theta, *_ = np.linalg.lstsq(Phi, np.asarray(inertias), rcond=None)
    return YawInertiaModel(tuple(float(v) for v in theta), float(np.median(bs)))


def save_model(m: YawInertiaModel, path: Path) -> None:
    path.write_text(
        json.dumps(
            {"kind": "yaw_inertia", "theta_kg_m2": list(m.theta_kg_m2), "B_nm_s_per_rad": m.B_nm_s_per_rad},
            indent=2,
        )
        + "\n"
    )


def load_model(path: Path) -> YawInertiaModel:
    """A yaw inertia file, checked as every calibration is (:func:`load_calibration`)."""
    from pneuma.robot.control.calibration import load_calibration

    try:
        cal = load_calibration(path)
    except ValueError as exc:
        raise ValueError(f"{path} is not a yaw inertia calibration: {exc}") from None
    if not isinstance(cal, YawInertiaModel):
        raise ValueError(f"{path} is not a yaw inertia calibration")
    return cal
