"""Forceps friction identification (seed 000 3.2) and its calibration file."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from pneuma.robot.control.calibration import (
    BREAK_DETECT_RAD,
    _breakaways,
    identify_forceps_friction,
    load_calibration,
    load_friction,
    save_friction,
)
from pneuma.robot.control.forceps import ForcepsFriction
from pneuma.robot.experiments.forceps import identify_friction
from pneuma.robot.experiments.rig import make_plant, supervisor
from pneuma.robot.io import SensorFrame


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
    """Run by the robot's runtime on the plant with noise and a 10 % mismatch, without any friction
    compensation: the Coulomb levels D within 10 % of the plant's, and the breakaway levels (static
    ratio x D, the push the controller gives a stuck joint) within 8 % of the plant's static friction."""
    plant = make_plant()
    f = identify_friction(plant)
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


@pytest.mark.parametrize(
    ("body", "says"),
    [
        (
            '"C_nm_s_per_rad": [0.002, 0.001, 0.001], "D_nm": [0.009, 0.005], "mu_1": 0.2',
            "D_nm: List should have at least 3",
        ),
        (
            '"C_nm_s_per_rad": [0.002, 0.001, 0.001], "D_nm": [0.009, 0.005, 0.005], "mu_1": 50',
            "mu_1: Input should be less than or equal to 0.6",
        ),
        (
            '"C_nm_s_per_rad": [0.002, 0.001, 0.001], "D_nm": [0.009, 0.005, 0.005], "mu_1": "0.2"',
            "mu_1: Input should be a valid number",
        ),
        (
            '"C_nm_s_per_rad": [0.002, 0.001, 0.001], "D_nm": [0.009, 0.005, 0.005], "mu_1": 0.2, '
            '"static_ratio_1": [1000, 1, 1]',
            "static_ratio_1.0: Input should be less than or equal to 2",
        ),
    ],
)
def test_a_friction_file_out_of_its_physical_range_is_refused_with_the_field(
    tmp_path, body: str, says: str
) -> None:
    path = tmp_path / "friction.json"
    path.write_text('{"kind": "forceps_friction", ' + body + "}")
    with pytest.raises(ValueError, match=re.escape(says)):
        load_calibration(path)


def test_a_yaw_inertia_file_that_predicts_a_negative_inertia_is_refused(tmp_path) -> None:
    """Eq. (27) on a negative inertia would be positive feedback on J0."""
    path = tmp_path / "yaw.json"
    path.write_text(json.dumps({"kind": "yaw_inertia", "theta_kg_m2": [-0.1] * 7, "B_nm_s_per_rad": 0.1}))
    with pytest.raises(ValueError, match="predicts a yaw inertia of -"):
        load_calibration(path)


def test_files_that_are_not_calibrations_say_so(tmp_path) -> None:
    path = tmp_path / "x.json"
    for content in (b"[]", b'"x"', b'{"kind": "camera"}'):
        path.write_bytes(content)
        with pytest.raises(ValueError, match="not a calibration"):
            load_calibration(path)
    path.write_bytes(b"\xff\xfe{")
    with pytest.raises(ValueError, match="not UTF-8"):
        load_calibration(path)
    good = ForcepsFriction((2e-3, 1e-3, 1e-3), (9e-3, 5e-3, 5e-3), 0.21, (1.2, 1.4, 1.4))
    save_friction(good, path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # a byte-order mark from an editor
    assert load_calibration(path) == good


def test_identification_refuses_a_friction_compensated_forceps() -> None:
    """The robot's own compensation would hide the friction being measured."""
    sup = supervisor(make_plant())

    def servo(q_rad: np.ndarray) -> SensorFrame:
        raise AssertionError(f"a sweep started ({q_rad})")

    with pytest.raises(ValueError, match="without friction compensation"):
        identify_forceps_friction(servo, sup.forceps)
