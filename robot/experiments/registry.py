"""Every experiment, by name."""

from __future__ import annotations

from pneuma.robot.experiments import arm, forceps, grasper, haptics, rcm
from pneuma.robot.experiments.spec import Experiment

EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in [
        *forceps.EXPERIMENTS,
        *grasper.EXPERIMENTS,
        *haptics.EXPERIMENTS,
        *arm.EXPERIMENTS,
        *rcm.EXPERIMENTS,
    ]
}
