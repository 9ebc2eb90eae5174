"""The robot's eleven actuators, in the order every per-actuator array uses (valve commands,
chamber pressures, the plant's tables, the raw-IO frames)."""

from __future__ import annotations

ACTUATOR_NAMES = (
    "q0",
    "q1",
    "q2",
    "q3",
    "q4",
    "q5",
    "forceps_phi1",
    "forceps_phi_gL",
    "forceps_phi_gR",
    "grasper",
    "master",
)
"""Arm J0..J5, the forceps' three drives (seed 000 eq. (2)), the grasper's slave and master bellows."""
