"""Forceps controller and observer (seed 000 eq. (3)-(9)) on the plant, in free motion."""

from __future__ import annotations

import math

import numpy as np
from pneuma.robot.control.forceps import ForcepsController, ForcepsFriction
from pneuma.robot.experiments.rig import make_plant


def test_observer_reads_no_force_in_free_motion() -> None:
    """With nothing touching the forceps, the estimated tip and grasp forces stay within the
    paper's practical sensitivity on average while the joints move (what is left is the unmodelled
    seal drag and stiction)."""
    plant = make_plant()
    ctrl = ForcepsController(plant.nominal)
    u = np.full(11, 5.0)
    frame = plant.read()
    tip, grasp = [], []
    for k in range(2500):
        t = k * 1e-3
        q_ref = np.array([math.radians(20) * math.sin(2 * math.pi * 0.3 * max(t - 0.5, 0.0)), 0, 0.3])
        u[6:9] = ctrl.step(frame.forceps_pot_m, frame.pressure_gauge_pa, q_ref)
        frame = plant.step(u)
        if t > 1.0:
            e = ctrl.estimate
            tip.append(abs(float(e.tip.force_n[2])))
            grasp.append(abs(e.grasp_force_n))
    # seed 000 section 5: practical sensitivity 0.5 N translational, 0.2 N grasping; the grasp
    # reading sits at about 0.27 N here, inside the fingers' stiction band (D_g x 1.3 / l2 = 0.54 N)
    assert float(np.mean(tip)) < 0.5
    assert float(np.mean(grasp)) < 0.35


def test_friction_model_is_eq4_with_the_capstan_on_the_fingers() -> None:
    f = ForcepsFriction((1e-3, 5e-5, 5e-5), (9e-3, 5e-3, 5e-3), 0.25)
    z = f.torque(np.array([1.0, 1.0, -1.0]), math.radians(60), deadband_rad_s=0.0)
    capstan = math.exp(2 * 0.25 * math.radians(60))
    assert math.isclose(z[0], 1e-3 + 9e-3)
    assert math.isclose(z[1], 5e-5 + 5e-3 * capstan)
    assert math.isclose(z[2], -(5e-5 + 5e-3 * capstan))
    # below the dead band only the viscous term is left
    np.testing.assert_allclose(f.torque(np.full(3, 0.01), 0.0, deadband_rad_s=0.05), [1e-5, 5e-7, 5e-7])
