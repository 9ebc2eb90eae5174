"""``pneuma bench sim``'s accuracy half (pneuma.sim.bench): the integrator's bias against a 1 us
reference is a correctness property of the plant's step. Speed is not asserted."""

from __future__ import annotations

import numpy as np
import pytest
from pneuma.robot.model.params import NOMINAL
from pneuma.sim import bench
from pneuma.sim import layout as lay
from pneuma.sim.plant import Plant
from pneuma.sim.world import Environment, IntegratorConfig

ATM = NOMINAL.pneumatics.air.atmosphere_pa
BIAS_LIMIT_KPA = 0.5


@pytest.fixture(scope="module")
def plant_dt() -> float:
    dt = Plant().dt_s
    assert dt == pytest.approx(IntegratorConfig().dt_s)
    return dt


def test_fill_bias_at_the_plant_step_is_below_half_a_kilopascal(plant_dt: float) -> None:
    """Against the 1 us reference, an open-valve fill of every blocked chamber at the plant's step
    settles within 0.5 kPa of the reference, never strays from it by more along the way, and the
    centred spool's leak equilibrium (a balance of two flows) is as close."""
    settled, transient, equilibrium = bench.fill_bias_kpa(plant_dt)
    assert 0.0 <= settled < BIAS_LIMIT_KPA
    assert 0.0 <= transient < BIAS_LIMIT_KPA
    assert settled <= transient + 1e-12  # the last sample is one of the samples
    assert 0.0 <= equilibrium < BIAS_LIMIT_KPA


def test_blocked_fill_is_a_real_fill(plant_dt: float) -> None:
    """The comparison is meaningful: the blocked chambers go from mid pressure to the supply
    (chamber a) and to the atmosphere (chamber b), within [p_atm, p_supply] throughout."""
    p = bench.blocked_fill(plant_dt, 1.0, 0.3)
    assert p.shape == (300, lay.N_ACT, 2)
    P, _ = lay.build_tables(NOMINAL, Environment())
    ps = P[:, lay.K_PS]
    assert np.all(p >= ATM - 1.0)
    assert np.all(p <= ps[None, :, None] + 1.0)
    # full opening: supply -> a, b -> exhaust; both end within 1 kPa (the centre leak's share)
    np.testing.assert_allclose(p[-1, :, 0], ps, atol=1e3)
    has_b = P[:, lay.K_HASB] > 0
    np.testing.assert_allclose(p[-1, has_b, 1], ATM, atol=1e3)
    # and it was a transient: the first sample is still well short of the supply
    assert np.all(ps - p[0, :, 0] > 20e3)
