"""The fulcrum of a tool pivoting in its trocar, fitted to the shaft lines it swept: the automatic
RCM detection that seed 002 section 5 names as the next step after 2.3's registration at the tip.

Each line i passes through a point a_i (the tool tip) along the unit shaft axis d_i; its projector
P_i = I - d_i d_i' gives the distance of a point p from it as |P_i (p - a_i)|. The fulcrum minimises
the sum of squared distances, the normal equations sum_i P_i (p - a_i) = 0:

    A p = b,   A = sum_i P_i,   b = sum_i P_i a_i.

A's smallest eigenvalue over the number of lines is the lines' mean squared sine of tilt about
that eigenvector: along the shaft the fulcrum is seen only through the tilt, and parallel lines
leave it unobservable there. The covariance is sigma^2 A^-1, sigma^2 the residual variance (two
residual components a line, three unknowns), scaled by the residuals' integrated autocorrelation
time tau = 1 + 2 sum_k rho_k (in samples, summed while rho_k stays positive): the shaft's offset from
its trocar changes slowly, so neighbouring samples are not independent and N / tau of them count.
Pure numpy: no IO.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params.rcm import RcmDetectParams

F64 = NDArray[np.float64]

DEFAULT = RcmDetectParams()


@dataclass(frozen=True)
class RcmFit:
    """The fitted fulcrum and how far to trust it; ``refusal`` empty when it may be registered."""

    p_base_rcm_m: F64 | None
    """The point nearest to every line, base frame (None when the lines leave it undetermined)."""
    cov_base_m2: F64 | None
    """Its covariance, m^2 (3 x 3)."""
    std_max_m: float
    """The largest standard deviation, any direction, m (inf when undetermined)."""
    residual_rms_m: float
    """The lines' rms distance from the fitted point, m."""
    tilt_rms_rad: float
    """asin of sqrt(smallest eigenvalue of A / N): the spread of the shaft directions, rad."""
    depth_m: float
    """How far the last line's tip lies past the fulcrum along its shaft, m."""
    n_lines: int
    n_independent: float
    """N / tau: the lines that count as independent in the covariance."""
    refusal: str = ""

    @property
    def ok(self) -> bool:
        return not self.refusal


def normal_equations(p_base_tip_m: F64, d_base_axis: F64) -> tuple[F64, F64]:
    """A = sum (I - d d') and b = sum (I - d d') a for lines through ``p_base_tip_m`` (N x 3)
    along the unit axes ``d_base_axis`` (N x 3)."""
    a = np.asarray(p_base_tip_m, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(d_base_axis, dtype=np.float64).reshape(-1, 3)
    n = a.shape[0]
    A = n * np.eye(3) - d.T @ d
    b = a.sum(axis=0) - d.T @ np.einsum("ij,ij->i", d, a)
    return A, b


def line_distances_m(p_base_m: F64, p_base_tip_m: F64, d_base_axis: F64) -> F64:
    """The distance of ``p_base_m`` from each line (N)."""
    r = np.asarray(p_base_m, dtype=np.float64) - np.asarray(p_base_tip_m, dtype=np.float64)
    d = np.asarray(d_base_axis, dtype=np.float64)
    perp = r - np.einsum("ij,ij->i", r, d)[:, None] * d
    return np.asarray(np.linalg.norm(perp, axis=1), dtype=np.float64)


def autocorrelation_time(r: F64) -> float:
    """tau = 1 + 2 sum_k rho_k of the rows of ``r`` (N x m, a sequence of residual vectors): the
    autocorrelation of the demeaned sequence, summed over lags while it stays positive (the
    initial positive sequence); 1 for independent samples, at most N."""
    x = np.asarray(r, dtype=np.float64).reshape(len(r), -1)
    n = x.shape[0]
    if n < 2:
        return 1.0
    x = x - x.mean(axis=0)
    f = np.fft.rfft(x, 2 * n, axis=0)
    acf = np.fft.irfft((f * f.conj()).real, axis=0)[:n].sum(axis=1)
    if acf[0] <= 0.0:
        return 1.0
    rho = acf[1:] / acf[0]
    stop = np.flatnonzero(rho <= 0.0)
    k = int(stop[0]) if stop.size else rho.size
    return float(min(n, 1.0 + 2.0 * float(rho[:k].sum())))


def fit_fulcrum(
    p_base_tip_m: F64,
    d_base_axis: F64,
    shaft_length_m: float = math.inf,
    params: RcmDetectParams = DEFAULT,
) -> RcmFit:
    """The fulcrum of the shaft lines through the tips ``p_base_tip_m`` (N x 3, m) along the shaft
    axes ``d_base_axis`` (N x 3, unit, pointing from the instrument to the tip), in the order they
    were sampled. Refused, with what was wrong and what
    would help, when there are too few lines, the motion did not tilt the tool enough to see the
    fulcrum along the shaft, the lines do not share one point, the fulcrum is not on the shaft
    between the tip and ``shaft_length_m`` behind it, or the fit is too uncertain."""
    a = np.asarray(p_base_tip_m, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(d_base_axis, dtype=np.float64).reshape(-1, 3)
    if a.shape != d.shape:
        raise ValueError(f"{a.shape[0]} tips for {d.shape[0]} shaft axes: give one of each per line")
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    n = a.shape[0]
    n_eff = float(n)
    min_tilt = math.degrees(params.min_tilt_rad)
    help_tilt = (
        f"tilt the tool at least {min_tilt * math.sqrt(2):.0f} deg each way about the trocar "
        "(a cone or a figure 8), with the tool inserted"
    )
    if n < params.min_lines_1:
        return RcmFit(
            None, None, math.inf, math.nan, math.nan, math.nan, n, n_eff,
            f"only {n} shaft lines seen while hand-guided (at least {params.min_lines_1}): guide the "
            f"inserted tool about the trocar for {params.min_lines_1 / params.sample_rate_hz:.0f} s "
            f"or more; {help_tilt}",
        )  # fmt: skip
    A, b = normal_equations(a, d)
    w, V = np.linalg.eigh(A)
    tilt = math.asin(min(1.0, math.sqrt(max(float(w[0]), 0.0) / n)))
    if tilt < params.min_tilt_rad:
        return RcmFit(
            None, None, math.inf, math.nan, tilt, math.nan, n, n_eff,
            f"the shaft tilted {math.degrees(tilt):.1f} deg rms about the trocar (at least "
            f"{min_tilt:.0f} deg): too little to see where along the shaft the fulcrum is; {help_tilt}",
        )  # fmt: skip
    p = V @ ((V.T @ b) / w)
    r = p - a
    r -= np.einsum("ij,ij->i", r, d)[:, None] * d  # P_i (p - a_i)
    dist = np.linalg.norm(r, axis=1)
    residual_rms = float(np.sqrt(np.mean(dist**2)))
    sigma2 = float(np.sum(dist**2)) / max(2 * n - 3, 1)
    tau = autocorrelation_time(r)
    n_eff = n / tau
    cov = sigma2 * tau * (V / w) @ V.T
    std_max = math.sqrt(max(float(np.linalg.eigvalsh(cov)[-1]), 0.0))
    depth = float((a[-1] - p) @ d[-1])
    refusal = ""
    if residual_rms > params.max_residual_rms_m:
        refusal = (
            f"the shaft lines pass {residual_rms * 1e3:.1f} mm rms from their nearest point (at most "
            f"{params.max_residual_rms_m * 1e3:.0f} mm): they share no fulcrum; insert the tool through "
            "the trocar first, then re-enter hand-guide and tilt it about that trocar only"
        )
    elif not 0.0 <= depth <= shaft_length_m:
        where = "beyond the tool tip" if depth < 0 else "behind the instrument"
        refusal = (
            f"the fitted fulcrum lies {abs(depth) * 1e3:.0f} mm {where}, not on the shaft: the tool was "
            f"not pivoting in a trocar; insert it and {help_tilt}"
        )
    elif std_max > params.max_std_m:
        refusal = (
            f"the fulcrum is uncertain by {std_max * 1e3:.1f} mm (at most {params.max_std_m * 1e3:.1f} mm): "
            f"guide longer, or tilt further ({math.degrees(tilt):.1f} deg rms so far)"
        )
    return RcmFit(p, cov, std_max, residual_rms, tilt, depth, n, n_eff, refusal)
