"""The plant in process as the robot's IO backend (:class:`pneuma.robot.io.base.RobotIO`), with the
simulation-only controls (:class:`pneuma.robot.io.base.SimControls`): ground truth, jigs, the trocar,
a hand on the tool and the operator's grip."""

from __future__ import annotations

from pneuma.robot.io.signals import F64, GroundTruth, SensorFrame
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.sim.plant import Plant
from pneuma.sim.world import (
    AbdominalWall,
    Environment,
    ForcepsJig,
    GraspJig,
    GripperObject,
    Mismatch,
    OperatorHand,
)


class SimIO:
    """The plant in process. By default it has the environment of a demonstration: an object between
    the grasper's fingers and the operator's hand on the master handle (its grip set by
    :meth:`set_grip`), and a trocar's abdominal wall once an RCM is registered. An experiment hands it
    a ``plant`` it built (its own environment, mismatch draw and noise) instead."""

    kind = "sim"

    def __init__(self, params: RobotParams = NOMINAL, seed: int = 0, plant: Plant | None = None) -> None:
        if plant is None:
            env = Environment(gripper_object=GripperObject(enabled=True), hand=OperatorHand(enabled=True))
            plant = Plant(nominal=params, env=env, mismatch=Mismatch(seed=seed), sensor_seed=seed + 1)
            plant.set_hand_grip(0.0)
        self.plant = plant

    def exchange(self, volts: F64, vent: bool) -> SensorFrame:
        self.plant.set_vent(vent)
        return self.plant.step(volts)

    def truth(self) -> GroundTruth:
        t = self.plant.truth()
        return GroundTruth(
            arm_q_rad=t.arm_q_rad,
            forceps_q_rad=t.forceps_q_rad,
            jig_force_n=t.jig_force_n,
            grasp_force_n=t.grasp_force_n,
            grasper_torque_nm=t.grasper_torque_nm,
            wall_force_n=t.wall_force_n,
        )

    def set_hand_guide_force(self, force_base_n: F64) -> None:
        self.plant.set_hand_guide_force(force_base_n)

    def set_grip(self, closure: float) -> None:
        self.plant.set_hand_grip(closure)

    def set_jig(self, jig: str) -> None:
        """Place a force-sensor jig at the forceps as in seed 000 4.2: ``z`` (a plane the tip presses
        on bending q1), ``y`` (bending q2), ``grasp`` (between the jaws) or ``none``."""
        if jig not in ("z", "y", "grasp", "none"):
            raise ValueError(f"unknown jig {jig!r}: use z, y, grasp or none")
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

    def set_trocar(self, p_base_rcm_m: F64 | None) -> None:
        env = self.plant.env
        r = p_base_rcm_m
        at = (0.0, 0.0, 0.0) if r is None else (float(r[0]), float(r[1]), float(r[2]))
        wall = AbdominalWall(enabled=r is not None, rcm_m=at)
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
