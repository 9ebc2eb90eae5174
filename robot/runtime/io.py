"""The one IO interface the controllers see, and the in-process simulated backend.

A backend advances one tick when it is written: it applies the valve voltages and returns the sensor
frame of the tick, so that with simulated IO the plant and the controllers advance in lockstep.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.sim.plant import Plant, Truth
from pneuma.sim.sensors import SensorFrame
from pneuma.sim.world import (
    AbdominalWall,
    Environment,
    ForcepsJig,
    GraspJig,
    GripperObject,
    Mismatch,
    OperatorHand,
)

F64 = NDArray[np.float64]
SAFE_VOLTS = np.full(11, NOMINAL.pneumatics.valve.centre_v)
"""Every valve centred (closed). With the dump valve open this is the vented safe state."""


class RobotIO(Protocol):
    kind: str

    def exchange(self, volts: F64, vent: bool) -> SensorFrame | None:
        """Send one tick's valve command (and the dump valve) and return the newest sensor frame
        (None if none arrived)."""
        ...

    def truth(self) -> Truth | None:
        """Ground truth, simulated IO only."""
        ...

    def set_hand_guide_force(self, force_base_n: F64) -> None: ...

    def set_grip(self, closure: float) -> None: ...

    def close(self) -> None: ...


class SimIO:
    """The plant in process, with the environment of a demonstration: a trocar's abdominal wall
    (once an RCM is registered), an object between the grasper's fingers and the operator's hand on
    the master handle (its grip set by the ``grip`` command)."""

    kind = "sim"

    def __init__(self, params: RobotParams = NOMINAL, seed: int = 0) -> None:
        env = Environment(gripper_object=GripperObject(enabled=True), hand=OperatorHand(enabled=True))
        self.plant = Plant(nominal=params, env=env, mismatch=Mismatch(seed=seed), sensor_seed=seed + 1)
        self.plant.set_hand_grip(0.0)

    def exchange(self, volts: F64, vent: bool) -> SensorFrame:
        self.plant.set_vent(vent)
        return self.plant.step(volts)

    def truth(self) -> Truth:
        return self.plant.truth()

    def set_hand_guide_force(self, force_base_n: F64) -> None:
        self.plant.set_hand_guide_force(force_base_n)

    def set_grip(self, closure: float) -> None:
        self.plant.set_hand_grip(closure)

    def set_jig(self, jig: str) -> None:
        """Place a force-sensor jig at the forceps as in seed 000 4.2: ``z`` (a plane the tip presses
        on bending q1), ``y`` (bending q2), ``grasp`` (between the jaws) or ``none``."""
        env = self.plant.env
        normal = {"z": (0.0, 0.0, 1.0), "y": (0.0, 1.0, 0.0)}.get(jig)
        self.plant.set_environment(
            Environment(
                forceps_jig=ForcepsJig(enabled=normal is not None, normal=normal or (0.0, 0.0, 1.0)),
                grasp_jig=GraspJig(enabled=jig == "grasp"),
                gripper_object=env.gripper_object,
                abdominal_wall=env.abdominal_wall,
                hand=env.hand,
            )
        )

    def set_trocar(self, rcm_m: F64 | None) -> None:
        env = self.plant.env
        at = (0.0, 0.0, 0.0) if rcm_m is None else (float(rcm_m[0]), float(rcm_m[1]), float(rcm_m[2]))
        wall = AbdominalWall(enabled=rcm_m is not None, rcm_m=at)
        self.plant.set_environment(
            Environment(
                forceps_jig=env.forceps_jig,
                grasp_jig=env.grasp_jig,
                gripper_object=env.gripper_object,
                abdominal_wall=wall,
                hand=env.hand,
            )
        )

    def close(self) -> None:
        pass
