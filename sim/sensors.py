"""Sensor models: what the robot's electronics read from the true state.

Quantisation to each sensor's resolution and Gaussian noise of its class (robot.model.params.sensors),
from a seeded generator so runs repeat to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params import SensorParams

F64 = NDArray[np.float64]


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


def quantise(x: F64 | float, step: float) -> F64:
    return np.round(np.asarray(x) / step) * step


# Layout of the flat vector of raw values the plant hands over (one vector op per stage).
_ENC, _POT, _FPOT, _GENC, _MENC, _PRES = (slice(0, 6), slice(6, 12), slice(12, 15), 15, 16, slice(17, 39))
N_RAW = 39


class SensorModel:
    """Turns a flat vector of true values into a :class:`SensorFrame`.

    The vector is ``[q_arm (6), q_arm (6), x_forceps (3), x_s, x_m, p_gauge (11 x [a, b])]``.
    """

    def __init__(self, params: SensorParams, seed: int, noise: bool = True) -> None:
        self.p = p = params
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        sigma = np.zeros(N_RAW)
        sigma[_POT] = p.joint_potentiometer_noise_rad_rms
        sigma[_FPOT] = p.potentiometer_noise_m_rms
        sigma[_PRES] = p.pressure_noise_pa_rms
        self.sigma = sigma if noise else np.zeros(N_RAW)
        step = np.ones(N_RAW)
        step[_ENC] = p.joint_encoder_resolution_rad
        step[_FPOT] = p.potentiometer_resolution_m
        step[_GENC] = step[_MENC] = p.linear_encoder_resolution_m
        step[_PRES] = p.pressure_resolution_pa
        self.step = step
        self.quantised = np.ones(N_RAW, dtype=bool)
        self.quantised[_POT] = False
        lo = np.full(N_RAW, -np.inf)
        hi = np.full(N_RAW, np.inf)
        lo[_FPOT], hi[_FPOT] = -p.potentiometer_travel_m / 2.0, p.potentiometer_travel_m / 2.0
        lo[_PRES], hi[_PRES] = 0.0, p.pressure_range_gauge_pa
        self.lo, self.hi = lo, hi
        self._zeros = np.zeros(N_RAW)

    def read(self, seq: int, stamp_s: float, S: F64, lin: F64, atm: float, has_b: F64) -> SensorFrame:
        """Sample every sensor from the plant state ``S`` (see :func:`pneuma.sim.kernel.sample`)."""
        from pneuma.sim import kernel

        normals = self.rng.standard_normal(N_RAW) if self.noise else self._zeros
        x = np.empty(N_RAW)
        kernel.sample(S, lin, atm, normals, self.sigma, self.step, self.quantised, self.lo, self.hi, has_b, x)
        return SensorFrame(
            seq=seq,
            stamp_s=stamp_s,
            arm_encoder_rad=x[_ENC],
            arm_pot_rad=x[_POT],
            forceps_pot_m=x[_FPOT],
            grasper_encoder_m=float(x[_GENC]),
            master_encoder_m=float(x[_MENC]),
            pressure_gauge_pa=x[_PRES].reshape(11, 2),
        )
