"""The lockstep rig: the robot's runtime ticked with the plant, and an experiment stopped with the
robot's reason when the robot refuses what it asks or leaves ENABLED."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pneuma.robot.experiments.rig import RobotRefusedError, check, make_plant, run, supervisor
from pneuma.robot.protocol import Mode, State


def test_run_ticks_the_robot_on_its_clock_and_streams_before_each_tick() -> None:
    plant = make_plant()
    sup = supervisor(plant)
    assert (sup.state, sup.mode) == (State.ENABLED, Mode.HOLD)
    before: list[float] = []
    after: list[tuple[float, float]] = []
    fractions: list[float] = []
    target = math.radians(5.0)

    def stream(t: float) -> None:
        before.append(t)
        check(sup.servo_forceps_jp(np.array([target, 0.0, 0.0])), "a forceps setpoint")

    run(sup, 0.6, stream, lambda t: after.append((t, sup.time_s)), fractions.append)
    assert len(before) == len(after) == 600
    assert before[0] == pytest.approx(1e-3) and before[-1] == pytest.approx(0.6)
    assert all(t == now for t, now in after), "after_tick sees the tick it follows"
    assert fractions[-1] == 1.0
    assert sup.forceps.q_cmd[0] == pytest.approx(target), "the streamed setpoint reached the forceps"
    assert abs(plant.truth().forceps_q_rad[0] - target) < math.radians(1.0), "and the forceps followed"


def test_a_refused_setpoint_stops_the_run_with_the_robots_reason() -> None:
    sup = supervisor(make_plant())

    def jump(t: float) -> None:
        check(sup.servo_forceps_jp(np.array([math.radians(30.0), 0.0, 0.0])), "a forceps setpoint")

    with pytest.raises(RobotRefusedError, match=r"refused a forceps setpoint: q1 would jump 30\.0 deg"):
        run(sup, 0.1, jump, lambda t: None, lambda f: None)


def test_a_robot_that_leaves_enabled_stops_the_run() -> None:
    sup = supervisor(make_plant())
    seen: list[float] = []

    def stop_at_50ms(t: float) -> None:
        if t >= 0.05:
            sup.estop()

    with pytest.raises(RobotRefusedError, match="went FAULT"):
        run(sup, 0.1, stop_at_50ms, seen.append, lambda f: None)
    assert len(seen) == 49, "nothing is recorded from the tick the robot stopped on"


def test_every_experiment_takes_the_mismatch_draw_and_its_size() -> None:
    """--set mismatch_seed=N and mismatch_pct=P on every experiment: P 0 is the nominal plant (a
    perfect model), and on one draw a larger P moves each perturbed parameter proportionally
    further from its nominal value."""
    from pneuma.robot.experiments.registry import EXPERIMENTS
    from pneuma.robot.experiments.rig import plant_of

    for e in EXPERIMENTS.values():
        assert {"mismatch_seed", "mismatch_pct"} <= set(e.params), e.name
    p = EXPERIMENTS["pivot"].resolve({"mismatch_seed": "3", "mismatch_pct": "0"})
    exact = plant_of(p)
    assert exact.params == exact.nominal
    m10 = plant_of(EXPERIMENTS["pivot"].resolve({"mismatch_seed": "3"})).params.arm.masses.M1_kg
    m20 = plant_of(
        EXPERIMENTS["pivot"].resolve({"mismatch_seed": "3", "mismatch_pct": "20"})
    ).params.arm.masses.M1_kg
    nominal = exact.nominal.arm.masses.M1_kg
    assert m10 != nominal
    assert (m20 - nominal) == pytest.approx(2.0 * (m10 - nominal))
