"""Every nominal parameter of the robot, in one place.

Each field carries its unit in its name's suffix and its source: the seed paper (``seed 000`` is the
wrist forceps, ``seed 001`` the grasping master-slave, ``seed 002`` the arm; see
``../shared/seeds/INDEX.md``) with the equation or table, or, where the seeds give no value, the reason
the value was chosen. ``pneuma model`` prints all of them.

Sign conventions, stated once:
- ``base``: origin on the yaw axis of J0 at the shoulder, +z up, +y forward (seed 002 Fig. 2).
- Elementary rotations are right-handed: R0 = Rz(q0), R1 = Rx(q1), R2 = Rx(q2), R3 = Ry(q3),
  R4 = Rx(q4), R5 = Ry(q5). This is the only assignment under which seed 002 eq. (19) follows from
  eq. (1); q2 is absolute (timing pulley, seed 002 section 2.1). Positive q1, q2 raise the arm.
- "Holding torque": the gravity functions return the torque an actuator must supply to hold a pose.
- Quaternions are (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

from pneuma.robot.model._param import group
from pneuma.robot.model.params.arm import (
    ArmDrives,
    ArmGeometry,
    ArmLimits,
    ArmMasses,
    ArmParams,
    GravityCompensation,
    Instrument,
    SliderCrank,
    YawInertia,
)
from pneuma.robot.model.params.dynamics import DynamicsParams
from pneuma.robot.model.params.forceps import ForcepsParams
from pneuma.robot.model.params.gains import GainParams
from pneuma.robot.model.params.grasper import GrasperParams, MasterHandleParams, SlaveGripperParams
from pneuma.robot.model.params.haptics import HapticEnvelope, HapticGuardParams
from pneuma.robot.model.params.pivot import PivotParams
from pneuma.robot.model.params.pneumatics import PneumaticParams
from pneuma.robot.model.params.rcm import RcmDetectParams
from pneuma.robot.model.params.safety import SafetyParams
from pneuma.robot.model.params.sensors import SensorParams


@dataclass(frozen=True)
class RobotParams:
    """The whole robot's nominal parameters: what the controllers believe."""

    arm: ArmParams = group(ArmParams)
    pivot: PivotParams = group(PivotParams)
    forceps: ForcepsParams = group(ForcepsParams)
    grasper: GrasperParams = group(GrasperParams)
    pneumatics: PneumaticParams = group(PneumaticParams)
    dynamics: DynamicsParams = group(DynamicsParams)
    sensors: SensorParams = group(SensorParams)
    gains: GainParams = group(GainParams)
    safety: SafetyParams = group(SafetyParams)
    rcm: RcmDetectParams = group(RcmDetectParams)
    haptics: HapticGuardParams = group(HapticGuardParams)
    haptic_envelope: HapticEnvelope = group(HapticEnvelope)


NOMINAL = RobotParams()
"""The nominal parameter set. The plant may use a perturbed copy (``dataclasses.replace``)."""

__all__ = [
    "NOMINAL",
    "ArmDrives",
    "ArmGeometry",
    "ArmLimits",
    "ArmMasses",
    "ArmParams",
    "DynamicsParams",
    "ForcepsParams",
    "GainParams",
    "GrasperParams",
    "GravityCompensation",
    "HapticEnvelope",
    "HapticGuardParams",
    "Instrument",
    "MasterHandleParams",
    "PivotParams",
    "PneumaticParams",
    "RcmDetectParams",
    "RobotParams",
    "SafetyParams",
    "SensorParams",
    "SlaveGripperParams",
    "SliderCrank",
    "YawInertia",
]
