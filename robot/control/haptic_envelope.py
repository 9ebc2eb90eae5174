"""The haptic gain limit the robot enforces: the least beta limit of the linearised bilateral loop
(:mod:`.stability`, model ``full``, seed 001 section 6) over a declared envelope of grasps, over a
margin. The envelope (robot/model/params/haptics.py, :class:`HapticEnvelope`) is a box of object
stiffness, opening and the hand's mass, damping and stiffness; the loop is linearised at each of its
32 corners and at Table 3's point. Stiffer objects and less damped hands lower the limit, and on a
grid of the box no point is below the corners' least (tested).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cache

from pneuma.robot.control.stability import TABLE_3, Grasp, beta_limit
from pneuma.robot.model import grasper as gm
from pneuma.robot.model.params import NOMINAL, RobotParams


@dataclass(frozen=True)
class EnvelopePoint:
    grasp: Grasp
    beta_limit: float
    """The linear loop's limit about this grasp (inf: stable at any gain the search tried)."""
    name: str
    """``table 3`` or the corner, as low/high per coordinate (e.g. ``K hi, open hi, m hi, c lo, k lo``)."""


@dataclass(frozen=True)
class Envelope:
    points: tuple[EnvelopePoint, ...]
    margin_1: float

    @property
    def least(self) -> EnvelopePoint:
        return min(self.points, key=lambda p: p.beta_limit)

    @property
    def beta_max(self) -> float:
        """What the robot accepts: the least limit over the margin."""
        return self.least.beta_limit / self.margin_1


def corners(params: RobotParams = NOMINAL) -> list[tuple[str, Grasp]]:
    """Table 3's grasp, then every corner of the envelope's box."""
    e = params.haptic_envelope
    axes = (
        ("K", e.object_stiffness_nm_per_m),
        ("open", e.opening_rad),
        ("m", e.hand_mass_kg),
        ("c", e.hand_damping_n_s_per_m),
        ("k", e.hand_stiffness_n_per_m),
    )
    out = [("table 3", TABLE_3)]
    for pick in itertools.product((0, 1), repeat=len(axes)):
        K, opening, m, c, k = (rng[i] for (_, rng), i in zip(axes, pick, strict=True))
        name = ", ".join(f"{a} {'hi' if i else 'lo'}" for (a, _), i in zip(axes, pick, strict=True))
        out.append((name, Grasp(K, opening, m, c, k, held_torque_nm(K, opening, params))))
    return out


def held_torque_nm(stiffness_nm_per_m: float, opening_rad: float, params: RobotParams = NOMINAL) -> float:
    """The torque a grasp of the envelope is linearised at: Table 3's, or less where a soft object at
    a small opening cannot take it before the jaws shut (the torque that leaves a tenth of the
    crank's travel)."""
    sl = params.grasper.slave
    room_m = 0.9 * sl.r_m - gm.piston_position(opening_rad, sl)
    return min(TABLE_3.torque_nm, stiffness_nm_per_m * room_m)


@cache
def envelope(params: RobotParams = NOMINAL) -> Envelope:
    """Every point's limit (computed once per parameter set: some 0.3 s)."""
    pts = tuple(EnvelopePoint(g, beta_limit(params, grasp=g), n) for n, g in corners(params))
    return Envelope(pts, params.haptic_envelope.margin_1)


def haptic_beta_max(params: RobotParams = NOMINAL) -> float:
    """The largest haptic gain the robot accepts (finite: a loop stable at any gain still gets the
    search's bound)."""
    b = envelope(params).beta_max
    return b if math.isfinite(b) else 2000.0 / params.haptic_envelope.margin_1
