"""The raw-IO protocol between the robot process and an IO board, over Zenoh.

A board (a microcontroller with zenoh-pico, a DAQ host, or ``pneuma sim-device``) publishes one
sensor frame per loop tick in raw counts, and takes valve commands in DAC counts; both carry
sequence numbers. The board keeps its own watchdog: with no valid command for
``BOARD_WATCHDOG_S`` it puts every valve in the safe state, centred with the dump valve closed, so
each chamber keeps its air and an inserted tool stays where it is when the robot process stalls; the
board vents only when a command asks for it (``"vent": true``). The counts' calibration to SI lives
on the robot side (:class:`Calibration`), so a board needs none.

Keys (``<id>`` the robot's id):

- ``pneuma/<id>/io/sensors`` (board ->): ``{"seq", "encoders": [6], "arm_pots": [6],
  "forceps_pots": [3], "grasper_encoder", "master_encoder", "pressures": [22]}``, integers;
  pressures are [a, b] per actuator, in the valve order of :mod:`pneuma.robot.io.signals`.
- ``pneuma/<id>/io/valves`` (-> board): ``{"seq", "dac": [11], "vent": bool}``, DAC counts
  0..4095 for 0..10 V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.io.signals import SensorFrame
from pneuma.robot.model.params import NOMINAL, SensorParams
from pneuma.robot.protocol import Message, key
from pydantic import Field

F64 = NDArray[np.float64]
SENSORS = "io/sensors"
VALVES = "io/valves"
BOARD_WATCHDOG_S = 0.030
"""With no valid valve command for this long a board holds: valves centred, dump valve closed."""
DAC_MAX = 4095
DAC_FULL_SCALE_V = 10.0


class RawSensors(Message):
    seq: int = Field(ge=0)
    encoders: list[int] = Field(min_length=6, max_length=6)
    arm_pots: list[int] = Field(min_length=6, max_length=6)
    forceps_pots: list[int] = Field(min_length=3, max_length=3)
    grasper_encoder: int
    master_encoder: int
    pressures: list[int] = Field(min_length=22, max_length=22)


class RawValves(Message):
    seq: int = Field(ge=0)
    dac: list[Annotated[int, Field(ge=0, le=DAC_MAX)]] = Field(min_length=11, max_length=11)
    vent: bool


@dataclass(frozen=True)
class Calibration:
    """Counts to SI for each channel (from the sensors' resolutions, ``pneuma model``)."""

    encoder_rad_per_count: float
    arm_pot_rad_per_count: float
    pot_m_per_count: float
    pot_offset_counts: int
    linear_m_per_count: float
    pressure_pa_per_count: float

    @staticmethod
    def nominal(s: SensorParams = NOMINAL.sensors) -> Calibration:
        return Calibration(
            encoder_rad_per_count=s.joint_encoder_resolution_rad,
            arm_pot_rad_per_count=2 * math.pi / 4096,
            pot_m_per_count=s.potentiometer_resolution_m,
            pot_offset_counts=2048,
            linear_m_per_count=s.linear_encoder_resolution_m,
            pressure_pa_per_count=s.pressure_resolution_pa,
        )

    # board side: SI -> counts (what a real board's ADCs produce)
    def to_raw(self, f: SensorFrame) -> RawSensors:
        def counts(x: F64 | float, per: float, offset: int = 0) -> list[int]:
            return [int(np.rint(v / per)) + offset for v in np.atleast_1d(x)]

        return RawSensors(
            seq=f.seq,
            encoders=counts(f.arm_encoder_rad, self.encoder_rad_per_count),
            arm_pots=counts(f.arm_pot_rad, self.arm_pot_rad_per_count),
            forceps_pots=counts(f.forceps_pot_m, self.pot_m_per_count, self.pot_offset_counts),
            grasper_encoder=counts(f.grasper_encoder_m, self.linear_m_per_count)[0],
            master_encoder=counts(f.master_encoder_m, self.linear_m_per_count)[0],
            pressures=counts(f.pressure_gauge_pa.ravel(), self.pressure_pa_per_count),
        )

    # robot side: counts -> SI
    def to_frame(self, r: RawSensors, stamp_s: float) -> SensorFrame:
        return SensorFrame(
            seq=r.seq,
            stamp_s=stamp_s,
            arm_encoder_rad=np.array(r.encoders, dtype=float) * self.encoder_rad_per_count,
            arm_pot_rad=np.array(r.arm_pots, dtype=float) * self.arm_pot_rad_per_count,
            forceps_pot_m=(np.array(r.forceps_pots, dtype=float) - self.pot_offset_counts)
            * self.pot_m_per_count,
            grasper_encoder_m=r.grasper_encoder * self.linear_m_per_count,
            master_encoder_m=r.master_encoder * self.linear_m_per_count,
            pressure_gauge_pa=np.array(r.pressures, dtype=float).reshape(11, 2) * self.pressure_pa_per_count,
        )


def volts_to_dac(volts: F64) -> list[int]:
    return [int(np.rint(min(max(v, 0.0), DAC_FULL_SCALE_V) / DAC_FULL_SCALE_V * DAC_MAX)) for v in volts]


def dac_to_volts(dac: list[int]) -> F64:
    return np.clip(np.array(dac, dtype=float), 0, DAC_MAX) / DAC_MAX * DAC_FULL_SCALE_V


def sensors_key(robot_id: str) -> str:
    return key(robot_id, SENSORS)


def valves_key(robot_id: str) -> str:
    return key(robot_id, VALVES)
