"""The signal types every layer shares: the sensor frame, the valve vector and its named slices,
the safe valve command, and the ground truth a simulation publishes.

The valve vector has one valve per actuator, in the actuator order of :mod:`pneuma.sim.layout`
(arm q0..q5, forceps cylinders, grasper slave cylinder, master bellows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params import NOMINAL

F64 = NDArray[np.float64]

N_VALVES = 11
"""One proportional valve per actuator."""
ARM_VALVES = slice(0, 6)
"""Arm joints q0..q5 (vanes J0, J3, J5; cylinders J1, J2, J4)."""
FORCEPS_VALVES = slice(6, 9)
"""The three forceps cylinders (seed 000 eq. (2))."""
SLAVE_VALVE = 9
"""The grasper's slave cylinder (x_s of seed 001 eq. (3))."""
MASTER_VALVE = 10
"""The master bellows (x_m of seed 001 eq. (1)); it has one chamber."""

SAFE_VOLTS: F64 = np.full(N_VALVES, NOMINAL.pneumatics.valve.centre_v)
"""Every valve centred: closed, so each chamber keeps its air. Read-only: copy it to change it."""
SAFE_VOLTS.setflags(write=False)


@dataclass(frozen=True)
class SensorFrame:
    """One sample of every sensor, in SI units (pressures gauge)."""

    seq: int
    stamp_s: float
    arm_encoder_rad: F64
    """(6,) joint encoders of q0..q5."""
    arm_pot_rad: F64
    """(6,) redundant joint potentiometers of q0..q5."""
    forceps_pot_m: F64
    """(3,) rod potentiometers of the forceps cylinders, from mid-stroke (x of seed 000 eq. (2))."""
    grasper_encoder_m: float
    """Slave piston position x_s (AS5311), seed 001 eq. (3)."""
    master_encoder_m: float
    """Bellows displacement x_m (AS5311), seed 001 eq. (1)."""
    pressure_gauge_pa: F64
    """(11, 2) chamber pressures [a, b] per actuator; the bellows has only a (b reads 0)."""


@dataclass(frozen=True)
class GroundTruth:
    """What a simulation knows and a robot cannot measure, for evaluation and display only (it is
    published on ``sim/truth``); never an input to a controller."""

    arm_q_rad: F64
    """(6,) true joint angles q0..q5."""
    forceps_q_rad: F64
    """(3,) true motion angles (q1, q2, q3) of seed 000 eq. (1)."""
    jig_force_n: F64
    """(3,) force the forceps tip applies to the jig (what its force sensor reads), forceps frame."""
    grasp_force_n: float
    """Grasping force the jaws apply to the grasp jig, at the jaw length."""
    grasper_torque_nm: float
    """The object's torque on the slave gripper, tau_ext of seed 001."""
    wall_force_n: F64
    """(3,) force of the abdominal wall on the shaft, base frame."""
