"""The lockstep rig: one plant and the controllers under test, advanced tick by tick."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pneuma.robot.experiments.spec import Progress
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.sim.plant import Plant
from pneuma.sim.sensors import SensorFrame
from pneuma.sim.world import Environment, Mismatch

TICK_S = 1e-3


def make_plant(
    env: Environment | None = None,
    seed: int = 0,
    noise: bool = True,
    mismatch_scale: float = 0.10,
    nominal: RobotParams = NOMINAL,
) -> Plant:
    """A plant with noise and a 10 % mismatch by default: the honest setting."""
    return Plant(
        nominal=nominal,
        env=env,
        mismatch=Mismatch(scale=mismatch_scale, seed=seed),
        sensor_seed=seed + 1,
        noise=noise,
    )


def run_loop(
    plant: Plant,
    duration_s: float,
    control: Callable[[float, SensorFrame], np.ndarray],
    record: Callable[[float, SensorFrame], None],
    progress: Progress,
) -> None:
    """Each tick: read the frame, let ``control`` compute the 11 valve voltages, step the plant,
    then ``record`` the new frame (the truth is read inside ``record`` when needed)."""
    n = round(duration_s / TICK_S)
    frame = plant.read()
    every = max(1, n // 100)
    for k in range(n):
        t = k * TICK_S
        u = control(t, frame)
        frame = plant.step(u)
        record(t + TICK_S, frame)
        if k % every == 0:
            progress(k / n)
    progress(1.0)
