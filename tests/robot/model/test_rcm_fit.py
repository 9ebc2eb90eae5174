"""The fulcrum fit (robot/model/rcm_fit.py): shaft lines through a known point, with noise, give
the point back within the uncertainty the fit reports; lines that leave it unobservable, share no
point or are too few are refused with a reason that says what would help."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from pneuma.robot.model.params.rcm import RcmDetectParams
from pneuma.robot.model.rcm_fit import fit_fulcrum, line_distances_m, normal_equations

P = RcmDetectParams()
AXIS = np.array([0.0, 1.0, 0.0])


def cone_lines(
    rcm: np.ndarray, tilt_rad: float, n: int, depth_m: float = 0.1, noise_m: float = 0.0, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """n shaft lines through ``rcm`` on a cone of half-angle ``tilt_rad`` about +y, tips ``depth_m``
    past it, each tip moved by Gaussian noise of ``noise_m`` (per axis)."""
    rng = np.random.default_rng(seed)
    phi = np.linspace(0.0, 6 * math.pi, n)
    d = np.stack(
        [math.sin(tilt_rad) * np.cos(phi), np.full(n, math.cos(tilt_rad)), math.sin(tilt_rad) * np.sin(phi)],
        axis=1,
    )
    tips = rcm + depth_m * d + rng.normal(0.0, noise_m, (n, 3))
    return tips, d


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-0.3, 0.3),
    y=st.floats(0.3, 0.8),
    z=st.floats(-0.3, 0.1),
    tilt_deg=st.floats(6.0, 25.0),
    seed=st.integers(0, 2**31),
)
def test_noiseless_lines_through_a_point_give_it_back(
    x: float, y: float, z: float, tilt_deg: float, seed: int
) -> None:
    """Lines through one point in any cone of at least 6 deg: the fit is that point to 1 um, with
    no residual, and is accepted."""
    rcm = np.array([x, y, z])
    tips, d = cone_lines(rcm, math.radians(tilt_deg), 200, seed=seed)
    fit = fit_fulcrum(tips, d, 0.4)
    assert fit.ok, fit.refusal
    assert fit.p_base_rcm_m is not None
    assert np.linalg.norm(fit.p_base_rcm_m - rcm) < 1e-6
    assert fit.residual_rms_m < 1e-9
    assert abs(fit.depth_m - 0.1) < 1e-6


def test_noisy_lines_land_within_the_reported_uncertainty() -> None:
    """With 0.3 mm of noise on the tips, over 20 draws: the error is within 3 reported standard
    deviations on every draw, and below 1 mm."""
    rcm = np.array([0.0, 0.6, -0.1])
    for seed in range(20):
        tips, d = cone_lines(rcm, math.radians(10.0), 600, noise_m=3e-4, seed=seed)
        fit = fit_fulcrum(tips, d, 0.4)
        assert fit.ok, fit.refusal
        assert fit.p_base_rcm_m is not None
        err = float(np.linalg.norm(fit.p_base_rcm_m - rcm))
        assert err < 3 * fit.std_max_m, (seed, err, fit.std_max_m)
        assert err < 1e-3


def test_the_uncertainty_shrinks_with_the_tilt() -> None:
    """The same noise: a 5 deg cone is more uncertain (along the shaft) than a 20 deg one."""
    rcm = np.array([0.0, 0.6, -0.1])
    small = fit_fulcrum(*cone_lines(rcm, math.radians(5.0), 600, noise_m=3e-4), 0.4)
    large = fit_fulcrum(*cone_lines(rcm, math.radians(20.0), 600, noise_m=3e-4), 0.4)
    assert small.std_max_m > 2 * large.std_max_m


def test_parallel_lines_are_refused_as_not_excited() -> None:
    """A tool only moved along its shaft (or shifted without tilting): the fulcrum is unobservable
    along the shaft; refused, the reason asks for a tilt about the trocar."""
    n = 300
    d = np.tile(AXIS, (n, 1))
    tips = np.array([0.0, 0.7, -0.1]) + np.linspace(0.0, 0.05, n)[:, None] * AXIS
    fit = fit_fulcrum(tips, d, 0.4)
    assert not fit.ok and fit.p_base_rcm_m is None
    assert "tilt" in fit.refusal and "deg" in fit.refusal
    slight = fit_fulcrum(*cone_lines(np.array([0.0, 0.6, -0.1]), math.radians(1.0), 300), 0.4)
    assert not slight.ok and "tilt the tool at least" in slight.refusal


def test_too_few_lines_are_refused() -> None:
    """Fewer lines than min_lines_1 (a hand that guided for a moment): refused, and the reason
    says how long to guide."""
    tips, d = cone_lines(np.array([0.0, 0.6, -0.1]), math.radians(10.0), P.min_lines_1 - 1)
    fit = fit_fulcrum(tips, d, 0.4)
    assert not fit.ok and "guide" in fit.refusal and str(P.min_lines_1) in fit.refusal
    empty = fit_fulcrum(np.zeros((0, 3)), np.zeros((0, 3)), 0.4)
    assert not empty.ok and "only 0" in empty.refusal


def test_lines_of_two_trocars_share_no_fulcrum() -> None:
    """Half the lines about one point, half about another 30 mm away: the residual is large and
    the fit refused, naming the lines' distance from their nearest point."""
    a = cone_lines(np.array([0.0, 0.6, -0.1]), math.radians(10.0), 200)
    b = cone_lines(np.array([0.03, 0.6, -0.1]), math.radians(10.0), 200)
    tips, d = np.vstack([a[0], b[0]]), np.vstack([a[1], b[1]])
    fit = fit_fulcrum(tips, d, 0.4)
    assert not fit.ok and "share no fulcrum" in fit.refusal


def test_a_fulcrum_beyond_the_tip_is_refused() -> None:
    """Lines that cross beyond the tips (not a trocar the tool passes through): refused."""
    tips, d = cone_lines(np.array([0.0, 0.6, -0.1]), math.radians(10.0), 200, depth_m=-0.05)
    fit = fit_fulcrum(tips, d, 0.4)
    assert not fit.ok and "beyond the tool tip" in fit.refusal


def test_too_uncertain_is_refused_with_what_would_help() -> None:
    """Noise so large the fit is several mm uncertain: refused, asking to guide longer or tilt
    further; the uncertainty is reported."""
    tips, d = cone_lines(np.array([0.0, 0.6, -0.1]), math.radians(6.0), 100, noise_m=5e-3)
    fit = fit_fulcrum(tips, d, 0.4, RcmDetectParams(max_residual_rms_m=1.0))
    assert not fit.ok and "uncertain" in fit.refusal and "tilt further" in fit.refusal
    assert fit.std_max_m > P.max_std_m


def test_normal_equations_and_distances_agree() -> None:
    """A p = b at the fitted point: the residual vectors sum to zero (the normal equations), and
    the distance of a line's own tip from it is zero."""
    tips, d = cone_lines(np.array([0.0, 0.6, -0.1]), math.radians(12.0), 50, noise_m=1e-3)
    A, b = normal_equations(tips, d)
    p = np.linalg.solve(A, b)
    r = (np.eye(3)[None] - d[:, :, None] * d[:, None, :]) @ (p - tips)[:, :, None]
    assert np.allclose(r.sum(axis=0), 0.0, atol=1e-12)
    assert np.allclose(line_distances_m(tips[0], tips[:1], d[:1]), 0.0)
    assert np.allclose(line_distances_m(p, tips, d), np.linalg.norm(r[:, :, 0], axis=1))
