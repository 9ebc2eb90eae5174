"""The simulated world around the robot: environment, integrator and model mismatch settings.

Every element of the environment can be switched on and off; values not in the seeds are chosen
here, with their reasons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class ForcepsJig:
    """A jig on a 6-axis force sensor that the forceps tip presses on (seed 000 4.2, Fig. 9-10).

    A plane in the forceps frame: contact when ``normal . tip > offset_m``. 20 N/mm: a thin pad on
    the seed's CFS018 sensor (itself far stiffer), so the tip sinks well under a millimetre at the
    forces of 4.2 and cannot rotate past the plane.
    """

    enabled: bool = False
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    offset_m: float = 0.0
    stiffness_n_per_m: float = 20000.0
    damping_n_s_per_m: float = 5.0


@dataclass(frozen=True)
class GraspJig:
    """A jig between the forceps jaws that stops them closing (seed 000 4.2, Fig. 11).

    Contact when the opening q3 is below ``contact_opening_rad``; the force is normal to the jaw at
    the jaw length l2.
    """

    enabled: bool = False
    contact_opening_rad: float = math.radians(10.0)
    stiffness_n_per_m: float = 20000.0
    damping_n_s_per_m: float = 5.0


@dataclass(frozen=True)
class GripperObject:
    """An object between the grasper's fingers (seed 001): a spring K_o on the piston travel.

    Contact once the piston passes ``contact_x_s_m`` (closing increases x_s, seed 001 eq. (3));
    K_o of seed 001 Table 3 is 60.2 N m per metre of piston travel. A force-sensor jig (7.2) is
    the same with a stiffer spring.
    """

    enabled: bool = False
    contact_x_s_m: float = 2.4e-3 * math.sin(math.radians(50.0 - 25.0))
    stiffness_nm_per_m: float = 60.2
    damping_nm_s_per_m: float = 0.05


@dataclass(frozen=True)
class AbdominalWall:
    """The abdominal wall at the trocar: pushes the shaft back toward the RCM when it leaves it.

    A lateral spring on the shaft's distance from the trocar point, ``rcm_m`` in ``base``; 300 N/m
    is in the range reported for insufflated abdominal walls.
    """

    enabled: bool = False
    rcm_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stiffness_n_per_m: float = 300.0
    update_period_s: float = 0.001


@dataclass(frozen=True)
class OperatorHand:
    """The operator's hand on the master handle: seed 001 Table 3 mass-spring-damper (m_h, c_h,
    k_h) about the position the grip command asks for, with the static force the bellows needs
    there, so that without haptic feedback the handle settles where the hand wants it."""

    enabled: bool = False
    mass_kg: float = 17.5
    damping_n_s_per_m: float = 175.0
    stiffness_n_per_m: float = 175.0


@dataclass(frozen=True)
class Environment:
    forceps_jig: ForcepsJig = field(default_factory=ForcepsJig)
    grasp_jig: GraspJig = field(default_factory=GraspJig)
    gripper_object: GripperObject = field(default_factory=GripperObject)
    abdominal_wall: AbdominalWall = field(default_factory=AbdominalWall)
    hand: OperatorHand = field(default_factory=OperatorHand)


@dataclass(frozen=True)
class IntegratorConfig:
    """Fixed-step integration. ``pneuma bench sim`` measures the bias of this step against a 1 us
    reference on a valve-fed chamber fill; 50 us keeps it far below 0.5 kPa (semi-implicit
    pressure update, so no stability limit)."""

    dt_s: float = 50e-6
    tick_s: float = 1e-3


@dataclass(frozen=True)
class Mismatch:
    """How far the plant's true parameters stray from the nominal ones the controllers use.

    Each listed physical parameter is scaled by a factor drawn uniformly in [1 - s, 1 + s] from a
    generator seeded with ``seed``; ``scale`` 0 is a perfect model.
    """

    scale: float = 0.10
    seed: int = 0
