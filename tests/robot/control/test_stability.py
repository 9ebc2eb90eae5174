"""Stability of the linearised bilateral grasping loop against the haptic gain beta (seed 001
section 6): the limit exists, separates stable from unstable, and moves the way the physics says
when the Table 3 impedances change."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from pneuma.robot.control import stability
from pneuma.robot.control.stability import BilateralPlantPoint
from pneuma.robot.model import grasper as gm
from pneuma.robot.model.params import NOMINAL, RobotParams

MODELS = ("paper", "full")


def limit_at(
    point: BilateralPlantPoint | None, model: str, params: RobotParams = NOMINAL, hi: float = 500.0
) -> float:
    """The smallest unstable beta by bisection on the eigenvalues of state_matrix(beta, point=...)."""

    def stable(beta: float) -> bool:
        eig = np.linalg.eigvals(stability.state_matrix(beta, params, model, point=point))
        return bool(eig.real.max() < stability.NEUTRAL_TOL)

    assert stable(0.0), "stable without haptic feedback"
    if stable(hi):
        return math.inf
    lo = 0.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("model", MODELS)
def test_beta_limit_is_finite_and_separates_stable_from_unstable(model: str) -> None:
    """beta_limit is a finite positive gain; just below it all eigenvalues are in the left
    half-plane, just above one is not, and beta = 0 and the default beta = 12 are stable."""
    lim = stability.beta_limit(model=model)
    assert math.isfinite(lim)
    assert lim > 0.0
    assert stability.is_stable(0.0, model=model)
    assert stability.is_stable(0.98 * lim, model=model)
    assert not stability.is_stable(1.02 * lim, model=model)
    assert stability.max_real_eig(1.02 * lim, model=model) > stability.NEUTRAL_TOL
    assert lim == pytest.approx(limit_at(None, model), rel=1e-6)


def with_injected_damping(b_n_s_per_m: float) -> RobotParams:
    g = dataclasses.replace(NOMINAL.gains.grasper, master_damping_n_s_per_m=b_n_s_per_m)
    return dataclasses.replace(NOMINAL, gains=dataclasses.replace(NOMINAL.gains, grasper=g))


def test_the_valve_line_and_filter_dynamics_do_not_raise_the_limit() -> None:
    """Adding the spool, the tube delay, the sampling and the controller's 20 Hz filter (``full``
    without its injected damping) to the ``paper`` model adds phase lag: the limit does not go up."""
    undamped = with_injected_damping(0.0)
    assert stability.beta_limit(undamped, model="full") <= stability.beta_limit(model="paper") * (1 + 1e-6)


def test_the_injected_damping_raises_the_limit_and_the_paper_model_ignores_it() -> None:
    """The display's damping on the handle (gains.master_damping_n_s_per_m) raises the full model's
    limit monotonically; the paper's loop has none, so its limit does not move."""
    limits = [
        stability.beta_limit(with_injected_damping(b), model="full") for b in (0.0, 100.0, 300.0, 500.0)
    ]
    assert all(b > 1.2 * a for a, b in itertools.pairwise(limits)), limits
    paper = stability.beta_limit(model="paper")
    assert stability.beta_limit(with_injected_damping(0.0), model="paper") == pytest.approx(paper, rel=1e-9)


def test_the_default_beta_of_7_3_is_stable() -> None:
    """Seed 001 7.3 runs beta = 12; the model the robot checks beta against keeps that stable."""
    assert stability.is_stable(NOMINAL.gains.grasper.beta_default_1, model="full")


@pytest.mark.parametrize("model", MODELS)
def test_a_stiffer_organ_lowers_the_limit(model: str) -> None:
    """Doubling the organ's K_o (Table 3) raises the loop gain through the object, so the limit
    falls; halving it raises the limit."""
    op = stability.operating_point()
    base = limit_at(op, model)
    stiff = limit_at(dataclasses.replace(op, K_o_nm_per_m=2.0 * op.K_o_nm_per_m), model)
    soft = limit_at(dataclasses.replace(op, K_o_nm_per_m=0.5 * op.K_o_nm_per_m), model)
    assert stiff < 0.95 * base
    assert soft > 1.05 * base


@pytest.mark.parametrize("model", MODELS)
def test_more_master_damping_raises_the_limit(model: str) -> None:
    """More damping on the master (bellows plus hand, c_b + c_h of Table 3) dissipates the displayed
    force's energy: the limit rises; less damping lowers it."""
    op = stability.operating_point()
    base = limit_at(op, model)
    damped = limit_at(dataclasses.replace(op, c_master_n_s_per_m=2.0 * op.c_master_n_s_per_m), model)
    light = limit_at(dataclasses.replace(op, c_master_n_s_per_m=0.5 * op.c_master_n_s_per_m), model)
    assert damped > 1.05 * base
    assert light < 0.95 * base


@pytest.mark.parametrize("model", MODELS)
def test_a_more_damped_bellows_in_the_params_raises_beta_limit(model: str) -> None:
    """The same through the parameters: a bellows damping c_b raised by the hand's c_h of Table 3
    (dataclasses.replace on the dynamics) reaches operating_point, and beta_limit rises."""
    g = NOMINAL.dynamics.grasper
    damped = dataclasses.replace(
        NOMINAL,
        dynamics=dataclasses.replace(
            NOMINAL.dynamics,
            grasper=dataclasses.replace(g, bellows_damping_n_s_per_m=g.bellows_damping_n_s_per_m + 175.0),
        ),
    )
    assert (
        stability.operating_point(damped).c_master_n_s_per_m > stability.operating_point().c_master_n_s_per_m
    )
    assert stability.beta_limit(damped, model=model) > 1.05 * stability.beta_limit(model=model)


def test_operating_point_is_a_grasp_of_the_table3_organ() -> None:
    """The linearisation point holds the asked torque: the piston is past the contact by
    tau / K_o, the master at x_s / alpha, and the master carries the hand of Table 3."""
    op = stability.operating_point(grasp=stability.Grasp(opening_rad=math.radians(25.0), torque_nm=0.03))
    x_c = gm.piston_position(math.radians(25.0))
    assert op.x_s_m == pytest.approx(x_c + 0.03 / op.K_o_nm_per_m)
    assert op.x_m_m == pytest.approx(op.x_s_m / NOMINAL.grasper.alpha_1)
    assert op.m_master_kg > NOMINAL.dynamics.grasper.bellows_mass_kg
    assert op.p_bellows_pa > NOMINAL.pneumatics.air.atmosphere_pa, "the bellows pushes back"


def test_unknown_model_is_refused() -> None:
    with pytest.raises(ValueError, match="'paper' or 'full'"):
        stability.state_matrix(1.0, model="bogus")
    with pytest.raises(ValueError, match="'paper' or 'full'"):
        stability.beta_limit(model="linear")
    with pytest.raises(ValueError):
        stability.is_stable(1.0, model="")
