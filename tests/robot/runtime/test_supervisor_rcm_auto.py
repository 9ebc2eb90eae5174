"""register_rcm's ``auto`` method (seed 002 section 5): the supervisor, ticked in lockstep with the
plant, collects the shaft lines while hand-guided, refuses a fulcrum the motion did not show, and
registers the one a hand tilting the inserted tool about the simulated trocar showed."""

from __future__ import annotations

import math

import numpy as np
from _supervisor_rig import Rig
from pneuma.robot.experiments import rcm as rcm_experiment
from pneuma.robot.experiments.rig import make_plant, supervisor
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.protocol import Mode

RCM = NOMINAL.rcm


def test_auto_is_refused_before_guiding_and_without_a_trocar() -> None:
    """Enabled in hold before any guiding: refused, too few lines, saying how long to guide.
    Hand-guided for 2 s with no trocar and no hand (the arm sags where its weight takes it): the
    lines show no fulcrum, refused; no RCM registered."""
    rig = Rig()
    rig.enable_still()
    r = rig.sup.register_rcm("auto")
    assert not r.ok and "only 0 shaft lines" in r.reason and "guide" in r.reason
    assert rig.sup.set_mode(Mode.HAND_GUIDE).ok
    rig.run(2.0)
    assert len(rig.sup.shaft_lines) >= RCM.min_lines_1
    r = rig.sup.register_rcm("auto")
    assert not r.ok and r.reason.startswith("auto RCM registration refused: ")
    assert rig.snap().rcm is None


def test_unknown_method_is_refused_and_tip_stays_the_default() -> None:
    """An unknown method: refused naming the methods. No method: the tip, as before."""
    rig = Rig()
    rig.enable_still()
    r = rig.sup.register_rcm("laser")
    assert not r.ok and "tip, auto" in r.reason
    assert rig.sup.register_rcm().ok
    assert rig.sup.rcm is not None and rig.sup.rcm_fit is None


def test_lines_are_decimated_and_bounded() -> None:
    """Hand-guided for 1 s at 1 kHz: about sample_rate_hz lines, not 1000; entering hand-guide
    again starts afresh; the buffer never holds more than buffer_s of lines."""
    rig = Rig()
    rig.enable_still()
    assert rig.sup.set_mode(Mode.HAND_GUIDE).ok
    rig.run(1.0)
    n = len(rig.sup.shaft_lines)
    assert abs(n - RCM.sample_rate_hz) <= 2, n
    assert rig.sup.set_mode(Mode.HOLD).ok
    rig.run(0.1)
    assert len(rig.sup.shaft_lines) == n  # only hand-guided lines are collected
    assert rig.sup.set_mode(Mode.HAND_GUIDE).ok
    assert len(rig.sup.shaft_lines) == 0
    assert rig.sup.shaft_lines.capacity == round(RCM.buffer_s * RCM.sample_rate_hz)


def test_auto_is_refused_when_not_tilted_then_registers_the_trocar_once_tilted() -> None:
    """The tool inserted through the simulated trocar and hand-guided through a 1 deg cone about
    it: refused as not tilted, with the tilt that would do. Hand-guide entered again and two cones
    of 10 deg (the rcm-detect experiment's hand): auto registers an RCM within 2 mm of the trocar,
    within the uncertainty bound, the event says it was automatic, and the robot can pivot about
    it."""
    plant = make_plant(seed=0)
    sup = supervisor(plant)
    p = {k: v.default for k, v in rcm_experiment.EXPERIMENTS[0].params.items()} | {"cycles": 2.0}
    trocar = pv.default_rcm(sup.p)
    axis0 = rcm_experiment.insert_through_trocar(
        sup, trocar, p["depth_m"], math.radians(p["axis_pitch_deg"]), lambda _: None
    )
    rcm_experiment.guide_about_trocar(
        sup, plant, trocar, axis0, p | {"tilt_deg": 1.0, "cycles": 0.5}, lambda _: None
    )
    r = sup.register_rcm("auto")
    assert not r.ok and "tilt the tool at least" in r.reason, r.reason
    assert sup.rcm is None
    rcm_experiment.guide_about_trocar(sup, plant, trocar, axis0, p, lambda _: None)
    sup.take_events()
    r = sup.register_rcm("auto")
    assert r.ok, r.reason
    assert sup.rcm is not None and sup.rcm_fit is not None
    assert np.linalg.norm(sup.rcm - trocar) < 2e-3
    assert sup.rcm_fit.std_max_m <= RCM.max_std_m
    events = sup.take_events()
    assert any(k == "rcm_registered" and "auto" in d for k, d in events), events
    assert sup.set_mode(Mode.HOLD).ok
    r = sup.set_mode(Mode.PIVOT)
    assert r.ok, r.reason
