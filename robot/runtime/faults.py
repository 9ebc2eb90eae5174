"""Fault detection on the sensor frames, and each fault's response: which valves it closes.

A fault never vents. Each one either keeps every actuator under its position controller, holding the
setpoint frozen where the arm is, or closes the valves of the actuators whose control cannot be
trusted (air trapped), the rest still holding (docs/safety.md has the table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pneuma.robot.io import N_VALVES, SensorFrame
from pneuma.robot.model.actuators import ACTUATOR_NAMES
from pneuma.robot.model.params import SafetyParams

ALL_VALVES: tuple[int, ...] = tuple(range(N_VALVES))


@dataclass(frozen=True)
class Fault:
    code: str
    """sensor_stale, pressure_implausible, encoder_pot_disagree, tracking_error or estop."""
    detail: str
    closes: tuple[int, ...] = ()
    """The actuators (valve indices) whose valves close; the others stay under control."""
    joint: int | None = None
    """The actuator it concerns, if one."""

    def __str__(self) -> str:
        return f"{self.code}: {self.detail}" if self.detail else self.code

    @property
    def key(self) -> tuple[str, int | None, bool]:
        return self.code, self.joint, bool(self.closes)


def sensor_stale(age_s: float | None) -> Fault:
    """No new sensor frame: no actuator has feedback, every valve closes."""
    detail = "no sensor frame yet" if age_s is None else f"no new sensor frame for {age_s * 1e3:.0f} ms"
    return Fault("sensor_stale", detail, ALL_VALVES)


def frame_faults(f: SensorFrame, s: SafetyParams) -> list[Fault]:
    """The implausible readings of one frame, each closing the valve of its own actuator: a chamber
    reading above ``pressure_max_gauge_pa`` (its force loop is blind), a joint whose encoder and
    potentiometer disagree by more than ``encoder_pot_disagreement_rad`` (its position is unknown)."""
    out: list[Fault] = []
    # every tick: one reduction each while all is well, the per-actuator work only past a limit
    if float(f.pressure_gauge_pa.max()) > s.pressure_max_gauge_pa:
        peak = f.pressure_gauge_pa.max(axis=1)
        for i in np.flatnonzero(peak > s.pressure_max_gauge_pa):
            j = int(i)
            out.append(
                Fault(
                    "pressure_implausible",
                    f"actuator {j} ({ACTUATOR_NAMES[j]}) reads {float(peak[j]) / 1e3:.0f} kPa",
                    (j,),
                    j,
                )
            )
    gap = abs(f.arm_encoder_rad - f.arm_pot_rad)
    if float(gap.max()) > s.encoder_pot_disagreement_rad:
        for i in np.flatnonzero(gap > s.encoder_pot_disagreement_rad):
            j = int(i)
            out.append(
                Fault(
                    "encoder_pot_disagree",
                    f"q{j} encoder and potentiometer {math.degrees(gap[j]):.1f} deg apart",
                    (j,),
                    j,
                )
            )
    return out


def tracking_error(joint: int, off_rad: float, again: bool) -> Fault:
    """A joint far from its setpoint for too long: the setpoint freezes where the arm is; if the
    same joint runs away again from the frozen setpoint its drive has failed and its valve closes."""
    detail = f"q{joint} {math.degrees(off_rad):.0f} deg from its setpoint"
    if again:
        return Fault("tracking_error", detail + " again: its valve is closed", (joint,), joint)
    return Fault("tracking_error", detail, (), joint)


ESTOP = Fault("estop", "")
"""The stop command: every setpoint frozen where the arm is, under control."""
