"""Seed 000 section 4: the wrist forceps' position control and force estimation experiments.

Each runs the robot's own runtime (:class:`pneuma.robot.runtime.supervisor.Supervisor`) in lockstep
with the plant: the references go through its forceps stream (``servo_forceps_jp``), the estimates
are read from its forceps controller, the truth from the plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict
from functools import lru_cache

import numpy as np
from pneuma.robot.control.calibration import IDENTIFICATION_CONFIG, identify_forceps_friction
from pneuma.robot.control.forceps import ForcepsFriction
from pneuma.robot.experiments.cache import cached
from pneuma.robot.experiments.rig import (
    MISMATCH,
    check,
    make_plant,
    mismatch_of,
    plant_of,
    run,
    supervisor,
    tick,
)
from pneuma.robot.experiments.spec import Experiment, Outcome, Param, Progress
from pneuma.robot.io.signals import SensorFrame
from pneuma.robot.runtime.supervisor import Supervisor
from pneuma.sim.plant import Plant
from pneuma.sim.world import Environment, ForcepsJig, GraspJig, Mismatch

SETTLE_S = 0.5
"""Hold at the start so the force loops charge the chambers before the reference moves."""
START_S = 1.0
"""The sinusoids start at full speed; the first second of motion (the start-up transient) is not
scored, as the seed's figures show the steady motion."""
LIMITED_RAD = 1e-9
"""A setpoint the controller took further than this from the reference streamed was changed by the
robot's limits (the round trip through the mechanical joints of eq. (1) is exact to 1e-15)."""


def identify_friction(plant: Plant) -> ForcepsFriction:
    """Seed 000 3.2's friction identification, run by the robot on ``plant``: its sweeps streamed
    through the robot's forceps stream, its forceps controller without friction compensation."""
    sup = supervisor(plant, config=IDENTIFICATION_CONFIG)

    def servo(q_rad: np.ndarray) -> SensorFrame:
        check(sup.servo_forceps_jp(q_rad), "an identification sweep's forceps setpoint")
        tick(sup, sup.time_s + sup.dt_s)
        assert sup.frame is not None
        return sup.frame

    return identify_forceps_friction(servo, sup.forceps)


def _friction_from(d: dict) -> ForcepsFriction:
    return ForcepsFriction(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


@lru_cache(maxsize=8)
def _identified(mismatch: Mismatch) -> ForcepsFriction:
    """The friction identified on the instrument of ``mismatch``, free of any jig (deterministic:
    the same draw and sensor noise give the same result, so it is kept, in this process and in
    :mod:`pneuma.robot.experiments.cache` for the next)."""
    return cached(
        "forceps-friction",
        f"seed{mismatch.seed}-scale{mismatch.scale!r}",
        lambda: identify_friction(make_plant(seed=mismatch.seed, mismatch_scale=mismatch.scale)),
        asdict,
        _friction_from,
    )


def _robot(p: dict[str, float], env: Environment | None = None) -> tuple[Plant, Supervisor]:
    """The plant (mismatch draw ``mismatch_seed``, ``mismatch_pct`` off) and the robot's runtime
    over it, enabled, its forceps on the friction model of Table 1 (``identify`` 0) or, as the seed
    did to obtain Table 1, on one identified first on this same instrument, off the jig
    (``identify`` 1)."""
    m = mismatch_of(p)
    plant = plant_of(p, env)
    calibrations = {f"identified on instrument {m.seed}": _identified(m)} if p["identify"] else None
    return plant, supervisor(plant, calibrations=calibrations)


class _Stream:
    """A forceps reference ``ref(t)`` (q1, q2, q3, rad) streamed to the robot each tick; counts
    the ticks whose setpoint the robot's limits changed (``limited``, a metric of every run)."""

    def __init__(self, sup: Supervisor, ref: Callable[[float], np.ndarray]) -> None:
        self.sup, self.ref = sup, ref
        self.q = np.zeros(3)
        self.limited = 0

    def before(self, t: float) -> None:
        self.q = self.ref(t)
        check(self.sup.servo_forceps_jp(self.q), "a forceps setpoint")

    def after(self, record: Callable[[float], None]) -> Callable[[float], None]:
        def after_tick(t: float) -> None:
            if float(np.max(np.abs(self.sup.forceps.q_cmd - self.q))) > LIMITED_RAD:
                self.limited += 1
            record(t)

        return after_tick

    def run(self, duration_s: float, record: Callable[[float], None], progress: Progress) -> None:
        run(self.sup, duration_s, self.before, self.after(record), progress)


def run_tracking(p: dict[str, float], progress: Progress) -> Outcome:
    """q1 and q2 sinusoids together (seed 000 4.1, Fig. 7)."""
    plant, sup = _robot(p)
    A = math.radians(p["amplitude_deg"])

    def ref(t: float) -> np.ndarray:
        s = max(t - SETTLE_S, 0.0)
        return np.array(
            [
                A * math.sin(2 * math.pi * p["freq_q1_hz"] * s),
                A * math.sin(2 * math.pi * p["freq_q2_hz"] * s),
                0.0,
            ]
        )

    t_log: list[float] = []
    err: list[np.ndarray] = []

    def record(t: float) -> None:
        if t > SETTLE_S + START_S:
            t_log.append(t)
            err.append(np.degrees(plant.truth().forceps_q_rad[:2] - ref(t)[:2]))

    stream = _Stream(sup, ref)
    stream.run(SETTLE_S + START_S + p["duration_s"], record, progress)
    e = np.abs(np.array(err))
    return Outcome(
        metrics={
            "mae_q1_deg": float(e[:, 0].mean()),
            "mae_q2_deg": float(e[:, 1].mean()),
            "max_err_q1_deg": float(e[:, 0].max()),
            "max_err_q2_deg": float(e[:, 1].max()),
            "setpoints_limited": stream.limited,
        },
        series={"t_s": t_log, "err_q1_deg": e[:, 0].tolist(), "err_q2_deg": e[:, 1].tolist()},
    )


def run_steps(p: dict[str, float], progress: Progress) -> Outcome:
    """A staircase reference, one step a second, on q1 or q2 (seed 000 4.1, Fig. 8)."""
    plant, sup = _robot(p)
    step = math.radians(p["step_deg"])
    joint = int(p["joint"]) - 1
    n_steps = int(p["steps"])
    settled: list[list[float]] = [[] for _ in range(n_steps + 1)]

    def level(t: float) -> int:
        return min(n_steps, int(max(t - SETTLE_S, 0.0)))

    def ref(t: float) -> np.ndarray:
        q = np.zeros(3)
        q[joint] = step * level(t)
        return q

    def record(t: float) -> None:
        k = level(t)
        into = (t - SETTLE_S) - k
        if t > SETTLE_S and into > 0.7:  # the last 0.3 s of each step
            settled[k].append(plant.truth().forceps_q_rad[joint])

    stream = _Stream(sup, ref)
    stream.run(SETTLE_S + n_steps + 1.0, record, progress)
    means = np.degrees([np.mean(s) for s in settled])
    targets = p["step_deg"] * np.arange(n_steps + 1)
    increments = np.diff(means)
    return Outcome(
        metrics={
            "steady_error_max_deg": float(np.max(np.abs(means - targets))),
            "resolved": bool(np.all(increments > p["step_deg"] / 2.0)),
            "increments_deg": increments.round(3).tolist(),
            "setpoints_limited": stream.limited,
        },
        series={"settled_deg": means.tolist(), "target_deg": targets.tolist()},
    )


def _force_run(p: dict[str, float], progress: Progress, axis: str) -> Outcome:
    """Press on the jig with a sinusoid and compare the observer with the jig's sensor (4.2). The
    reference starts at full speed from rest: its first second is the start-up, whose largest
    error is reported apart (``startup_max_error_n``), as forceps-tracking leaves it unscored."""
    if axis == "grasp":
        env = Environment(grasp_jig=GraspJig(enabled=True))
    else:
        normal = (0.0, 0.0, 1.0) if axis == "z" else (0.0, 1.0, 0.0)
        env = Environment(forceps_jig=ForcepsJig(enabled=True, normal=normal))
    plant, sup = _robot(p, env)
    A = math.radians(p["amplitude_deg"])
    opening0 = math.radians(20.0)

    def ref(t: float) -> np.ndarray:
        s = max(t - SETTLE_S, 0.0)
        wave = A * math.sin(2 * math.pi * p["freq_hz"] * s)
        if axis == "z":
            return np.array([wave, 0.0, 0.0])
        if axis == "y":
            return np.array([0.0, wave, 0.0])
        # the opening closes past the jig (at 10 deg) and opens again, from 20 deg open
        return np.array([0.0, 0.0, opening0 - wave])

    est: list[float] = []
    true: list[float] = []
    t_log: list[float] = []
    startup: list[float] = []

    def record(t: float) -> None:
        if t <= SETTLE_S:
            return
        tr = plant.truth()
        e = sup.forceps.estimate
        if axis == "grasp":
            # eq. (9) on the opening angle q3: a squeeze is a negative (closing) torque
            est_n, true_n = -e.grasp_force_n, tr.grasp_force_n
        else:
            k = 2 if axis == "z" else 1
            est_n = float(e.tip.force_n[k]) if e.tip.valid[k] else 0.0
            true_n = float(tr.jig_force_n[k])
        if t <= SETTLE_S + START_S:  # the start-up, scored apart (as forceps-tracking does)
            startup.append(abs(est_n - true_n))
            return
        est.append(est_n)
        true.append(true_n)
        t_log.append(t)

    duration = START_S + p["periods"] / p["freq_hz"]  # the periods scored follow the start-up
    stream = _Stream(sup, ref)
    stream.run(SETTLE_S + duration, record, progress)
    est_a, true_a = np.array(est), np.array(true)
    err = np.abs(est_a - true_a)
    max_force = float(np.max(np.abs(true_a)))
    return Outcome(
        metrics={
            "max_error_n": float(err.max()),
            "mean_error_n": float(err.mean()),
            "max_force_n": max_force,
            "error_ratio": float(err.max() / max_force) if max_force > 0 else math.inf,
            "startup_max_error_n": max(startup),
            "setpoints_limited": stream.limited,
        },
        series={"t_s": t_log, "estimated_n": est, "true_n": true},
    )


def run_force_z(p: dict[str, float], progress: Progress) -> Outcome:
    return _force_run(p, progress, "z")


def run_force_y(p: dict[str, float], progress: Progress) -> Outcome:
    return _force_run(p, progress, "y")


def run_force_grasp(p: dict[str, float], progress: Progress) -> Outcome:
    return _force_run(p, progress, "grasp")


IDENTIFY = Param(
    1, 0, 1, "1", "1: identify the friction model first (seed 000 3.2); 0: use Table 1", integer=True
)


def _force_params(freq: float) -> dict[str, Param]:
    return {
        "identify": IDENTIFY,
        **MISMATCH,
        "amplitude_deg": Param(30.0, 5.0, 60.0, "deg", "sinusoid amplitude"),
        "freq_hz": Param(freq, 0.05, 2.0, "Hz", "sinusoid frequency"),
        "periods": Param(2.0, 0.5, 20.0, "1", "how many periods to score, after the 1 s start-up"),
    }


EXPERIMENTS = [
    Experiment(
        name="forceps-tracking",
        seed_ref="seed 000 4.1, Fig. 7",
        summary="q1 and q2 follow 60 deg sinusoids at 0.4 and 0.5 Hz together",
        params={
            "identify": IDENTIFY,
            **MISMATCH,
            "amplitude_deg": Param(60.0, 1.0, 90.0, "deg", "amplitude of both sinusoids"),
            "freq_q1_hz": Param(0.4, 0.05, 2.0, "Hz", "q1 frequency"),
            "freq_q2_hz": Param(0.5, 0.05, 2.0, "Hz", "q2 frequency"),
            "duration_s": Param(10.0, 0.5, 120.0, "s", "length of the run after settling"),
        },
        paper={"mae_q1_deg": 0.87, "mae_q2_deg": 0.59, "max_err_q1_deg": 2.0, "max_err_q2_deg": 2.0},
        run=run_tracking,
        fast={"duration_s": 3.0},
    ),
    Experiment(
        name="forceps-steps",
        seed_ref="seed 000 4.1, Fig. 8",
        summary="a staircase reference, one step per second: the position resolution",
        params={
            "identify": IDENTIFY,
            **MISMATCH,
            "step_deg": Param(1.0, 0.1, 10.0, "deg", "step height"),
            "joint": Param(1, 1, 2, "1", "which joint, q1 or q2", integer=True),
            "steps": Param(8, 2, 30, "1", "number of steps", integer=True),
        },
        paper={"steady_error_max_deg": 1.0, "resolved": True},
        run=run_steps,
        fast={"steps": 3, "identify": 0},
    ),
    Experiment(
        name="force-z",
        seed_ref="seed 000 4.2, Fig. 9",
        summary="q1 presses the tip on a jig along Z; observer against the force sensor",
        params=_force_params(0.2),
        paper={"max_error_n": 0.48, "mean_error_n": 0.16, "error_ratio": 0.2},
        run=run_force_z,
        fast={"periods": 1.0},
    ),
    Experiment(
        name="force-y",
        seed_ref="seed 000 4.2, Fig. 10",
        summary="q2 presses the tip on a jig along Y; observer against the force sensor",
        params=_force_params(0.3),
        paper={"max_error_n": 1.0, "mean_error_n": 0.40, "error_ratio": 0.2},
        run=run_force_y,
        fast={"periods": 1.0},
    ),
    Experiment(
        name="force-grasp",
        seed_ref="seed 000 4.2, Fig. 11",
        summary="q3 closes the jaws on a jig; grasp force observer against the sensor",
        params=_force_params(0.3),
        paper={"max_error_n": 0.60, "mean_error_n": 0.17, "error_ratio": 0.2},
        run=run_force_grasp,
        fast={"periods": 1.0},
    ),
]
