"""Forceps friction identification (seed 000 3.2) and its calibration file."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pneuma.robot.control.calibration import (
    BREAK_DETECT_RAD,
    _breakaways,
    identify_forceps_friction,
    load_friction,
    save_friction,
)
from pneuma.robot.control.forceps import ForcepsFriction
from pneuma.robot.experiments.rig import make_plant


def test_a_reversal_reads_the_torque_the_joint_stood_against_until_it_moved() -> None:
    """A synthetic reversal: the torque ramps the new way from -8 mN m while the joint stands
    still, the joint breaks free at +7 mN m and the torque then falls back to +5 (sliding). The
    breakaway read is the 7 mN m, not the later sliding torque nor the pre-reversal one."""
    n, k_break = 600, 320
    tau = np.empty(n)
    tau[:k_break] = np.linspace(-8e-3, 7e-3, k_break)  # 47 mN m/s, as the slow sweep's PD builds it
    tau[k_break:] = 5e-3
    phi = np.zeros(n)
    phi[k_break:] = np.arange(n - k_break) * 1e-3 * 0.3  # 0.3 rad/s once free
    phi[:30] = np.linspace(0.05, 0.0, 30)  # still coming the old way after the reversal at 20
    (direction, peak), *rest = _breakaways(tau, phi, [(0, -1.0), (20, 1.0)], window=500)
    assert not rest and direction == 1.0
    assert peak == pytest.approx(7e-3, abs=0.2e-3)


def test_a_joint_that_never_moves_gives_no_breakaway() -> None:
    tau = np.linspace(0.0, 20e-3, 300)
    phi = np.full(300, 0.1)
    phi[150:] += BREAK_DETECT_RAD / 2  # a jitter under the detection threshold
    assert _breakaways(tau, phi, [(0, -1.0), (10, 1.0)], window=280) == []


def test_identification_on_the_plant_recovers_its_coulomb_and_breakaway_levels() -> None:
    """On the plant with noise and a 10 % mismatch, without any friction compensation: the Coulomb
    levels D within 10 % of the plant's, and the breakaway levels (static ratio x D, the push the
    controller gives a stuck joint) within 8 % of the plant's static friction."""
    plant = make_plant()
    f = identify_forceps_friction(plant.step, plant.read(), plant.nominal)
    true = plant.params
    true_d = np.array([true.forceps.D1_nm, true.forceps.Dg_nm, true.forceps.Dg_nm])
    true_static = true.dynamics.forceps.static_ratio_1 * true_d
    np.testing.assert_allclose(f.D_nm, true_d, rtol=0.10)
    np.testing.assert_allclose(np.array(f.static_ratio_1) * np.array(f.D_nm), true_static, rtol=0.08)
    assert all(r > 1.0 for r in f.static_ratio_1)
    assert f.mu_1 == pytest.approx(true.forceps.mu_1, rel=0.2)


def test_friction_calibration_round_trips_through_its_file(tmp_path) -> None:
    f = ForcepsFriction((2e-3, 1e-3, 1.1e-3), (9e-3, 5e-3, 5.1e-3), 0.21, (1.3, 1.45, 1.4))
    path = tmp_path / "friction.json"
    save_friction(f, path)
    assert load_friction(path) == f


def test_an_older_friction_file_loads_as_eq4_alone(tmp_path) -> None:
    """A calibration saved before the breakaway was identified has no static ratio: eq. (4) alone."""
    path = tmp_path / "friction.json"
    path.write_text(
        json.dumps(
            {"kind": "forceps_friction", "C_nm_s_per_rad": [1e-3] * 3, "D_nm": [5e-3] * 3, "mu_1": 0.25}
        )
    )
    f = load_friction(path)
    assert f.static_ratio_1 == (1.0, 1.0, 1.0)
    assert math.isclose(f.mu_1, 0.25)
