"""The robot's IO layer: the signal types every layer shares and the IO interface.

Nothing here imports the simulator; the simulator implements :class:`RobotIO` and
:class:`SimControls` from its own package (:mod:`pneuma.sim.robot_io`). The hardware backend is
:mod:`pneuma.robot.io.device` (imported on its own: it needs Zenoh).
"""

from pneuma.robot.io.base import RobotIO, SimControls
from pneuma.robot.io.signals import (
    ARM_VALVES,
    FORCEPS_VALVES,
    MASTER_VALVE,
    N_VALVES,
    SAFE_VOLTS,
    SLAVE_VALVE,
    GroundTruth,
    SensorFrame,
)

__all__ = [
    "ARM_VALVES",
    "FORCEPS_VALVES",
    "MASTER_VALVE",
    "N_VALVES",
    "SAFE_VOLTS",
    "SLAVE_VALVE",
    "GroundTruth",
    "RobotIO",
    "SensorFrame",
    "SimControls",
]
