"""The controller variants an experiment compares, in one frozen choice. The defaults are what the
robot runs; the gains themselves are parameters (:mod:`pneuma.robot.model.params.gains`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ControllerConfig:
    variable_yaw_gain: bool = True
    """Seed 002 eq. (26)-(28): the yaw PD gain from the inertia estimate (omega_n 2 Hz, zeta 0.5).
    False: Table 1's fixed K_pp = 16, K_pd = 0.3 of sections 4.1-4.2."""
    arm_gravity_compensation: bool = True
    """Seed 002 eq. (18)-(19): the arm's and the instrument's weight fed forward."""
    arm_friction_compensation: bool = True
    """Seed 002 4.3's proposal: the nominal Coulomb and viscous friction on the reference velocity."""
    forceps_friction_compensation: bool = True
    """Seed 000 eq. (4): the friction model fed forward in the forceps' position loop."""
    slave_viscosity_compensation: bool = True
    """Seed 001 eq. (21): the slave's viscous force taken out of the grasp torque estimate."""
    haptic_passivity: bool = True
    """The master's passivity observer and controller (Hannaford and Ryu 2002), and the displayed
    gain it lowers when that is not enough; False: eq. (22)'s display alone (as seed 001)."""
