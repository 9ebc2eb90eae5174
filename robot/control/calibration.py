"""Calibration procedures run on the robot (or the plant), whose results the controllers load.

- forceps friction identification (seed 000 3.2): Coulomb terms D from slow motion, viscous C from
  fast motion, the capstan mu from the fingers' Coulomb level with the first joint bent;
- yaw inertia estimation (seed 002 eq. (29)-(32), section 4.1): see ``inertia.py``.

Each takes a ``step(valves) -> SensorFrame`` callable, so the same code drives the plant in process
or the robot through its IO, and sees only sensor readings.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np
from pneuma.robot.control.forceps import ForcepsController, ForcepsFriction
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.sim.sensors import SensorFrame

Step = Callable[[np.ndarray], SensorFrame]
SLOW_RAD_S = 0.3
FAST_RAD_S = 2.0
SWEEP_RAD = math.radians(35.0)
CAPSTAN_Q1_RAD = math.radians(60.0)


def _sweep(
    step: Step,
    frame: SensorFrame,
    ctrl: ForcepsController,
    joint: int,
    speed: float,
    q_base: np.ndarray,
    cycles: int = 2,
) -> tuple[SensorFrame, list[float], list[float]]:
    """Triangle-wave the mechanical joint ``joint`` at ``speed``; return the torques and the ramp
    velocities sampled in the constant-speed middle of each ramp."""
    from pneuma.robot.model import forceps as fm

    u = np.full(11, 5.0)
    phi_base = fm.phi_from_q(q_base)
    half = SWEEP_RAD / speed  # seconds per ramp from -A to +A is 2A / speed
    period = 4.0 * half
    n = round(cycles * period / 1e-3)
    tau, vel = [], []
    for k in range(n):
        t = k * 1e-3
        ph = (t % period) / period
        tri = 4.0 * ph - 1.0 if ph < 0.5 else 3.0 - 4.0 * ph  # -1..1
        phi_ref = phi_base.copy()
        phi_ref[joint] += SWEEP_RAD * tri
        u[6:9] = ctrl.step(frame.forceps_pot_m, frame.pressure_gauge_pa, fm.q_from_phi(phi_ref))
        frame = step(u)
        in_ramp = min(abs(ph - 0.25), abs(ph - 0.75)) < 0.12
        if k * 1e-3 > period / 2 and in_ramp:
            # the commanded ramp speed: at constant speed the joint follows it, and it is noise-free
            tau.append(float(ctrl.measured_torque(frame.pressure_gauge_pa)[joint]))
            vel.append(speed if ph < 0.5 else -speed)
    return frame, tau, vel


def identify_forceps_friction(
    step: Step, frame: SensorFrame, params: RobotParams = NOMINAL
) -> ForcepsFriction:
    """Fit tau = C phi' + D sgn(phi') per joint from slow and fast sweeps (seed 000 3.2)."""
    # Identification runs without friction compensation, as on a new instrument.
    ctrl = ForcepsController(params, friction_compensation=False)
    C, D = [0.0] * 3, [0.0] * 3
    for j in range(3):
        taus, vels = [], []
        for speed in (SLOW_RAD_S, FAST_RAD_S):
            frame, tau, vel = _sweep(step, frame, ctrl, j, speed, np.zeros(3))
            taus += tau
            vels += vel
        v = np.array(vels)
        # tau = C v + D sgn(v) + b: b absorbs a constant load (rod-area imbalance, gravity)
        A = np.stack([v, np.sign(v), np.ones_like(v)], 1)
        (c, d, _b), *_ = np.linalg.lstsq(A, np.array(taus), rcond=None)
        C[j], D[j] = max(float(c), 0.0), max(float(d), 0.0)
    # Capstan factor: the fingers' Coulomb level with q1 bent, exp(2 mu |q1|) (eq. (4)).
    _, tau, vel = _sweep(step, frame, ctrl, 1, SLOW_RAD_S, np.array([CAPSTAN_Q1_RAD, 0.0, 0.0]))
    v = np.array(vel)
    t_arr = np.array(tau) - C[1] * v
    d_bent = 0.5 * float(np.mean(t_arr[v > 0]) - np.mean(t_arr[v < 0]))
    mu = math.log(max(d_bent, 1e-9) / max(D[1], 1e-9)) / (2.0 * CAPSTAN_Q1_RAD)
    return ForcepsFriction((C[0], C[1], C[2]), (D[0], D[1], D[2]), max(mu, 0.0))


def save_friction(f: ForcepsFriction, path: Path) -> None:
    path.write_text(json.dumps({"kind": "forceps_friction", **asdict(f)}, indent=2) + "\n")


def load_friction(path: Path) -> ForcepsFriction:
    doc = json.loads(path.read_text())
    if doc.get("kind") != "forceps_friction":
        raise ValueError(f"{path} is not a forceps friction calibration")
    return ForcepsFriction(tuple(doc["C_nm_s_per_rad"]), tuple(doc["D_nm"]), float(doc["mu_1"]))
