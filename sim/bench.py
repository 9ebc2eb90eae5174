"""``pneuma bench sim``: the plant's speed and its integrator's accuracy.

- ``sim_rtf``: simulated seconds per wall second, whole robot (11 actuators), valves held at a fixed
  command, through the public :meth:`Plant.step` (sensors sampled every tick). Median of repeats.
- ``lockstep_rtf``: the same with the robot's own runtime in the loop, as every experiment runs it:
  the :class:`~pneuma.robot.runtime.supervisor.Supervisor` over :class:`~pneuma.sim.robot_io.SimIO`,
  ENABLED in hold (the arm cascades and the forceps controller, the watchdogs and fault checks),
  ticked in lockstep with the plant, no threads, no Zenoh. ``tick_us``: its wall time per tick,
  ``plant_us`` the plant's share.
- ``*_cpu``: the same by the thread's CPU time instead of the wall clock: what a core of its own
  gives, on a host shared with other work (the wall-clock figures are what this run got).
- ``step_us``: wall time of one kernel step (all 11 actuators), median.
- ``bias_kpa``: a blocked cylinder chamber filled through a fully open valve, integrated at the
  plant's step and at a 1 us reference; the largest difference of the settled pressures, also for
  the centred (leaking) spool's equilibrium, which depends on the balance of two flows.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pneuma.robot.model.params import NOMINAL
from pneuma.sim import kernel
from pneuma.sim.layout import K_PMAX, K_PMIN, N_ACT, build_tables
from pneuma.sim.plant import Plant
from pneuma.sim.world import Environment, IntegratorConfig

REFERENCE_DT_S = 1e-6


@dataclass(frozen=True)
class SimBench:
    sim_rtf: float
    sim_rtf_cpu: float
    lockstep_rtf: float
    lockstep_rtf_cpu: float
    tick_us: float
    plant_us: float
    step_us: float
    bias_kpa: float
    fill_bias_kpa: float
    fill_transient_kpa: float
    equilibrium_bias_kpa: float
    dt_s: float
    rtf_samples: tuple[float, ...]
    lockstep_samples: tuple[float, ...]

    def as_dict(self) -> dict[str, object]:
        return {
            "sim_rtf": self.sim_rtf,
            "sim_rtf_cpu": self.sim_rtf_cpu,
            "lockstep_rtf": self.lockstep_rtf,
            "lockstep_rtf_cpu": self.lockstep_rtf_cpu,
            "tick_us": self.tick_us,
            "plant_us": self.plant_us,
            "step_us": self.step_us,
            "bias_kpa": self.bias_kpa,
            "fill_bias_kpa": self.fill_bias_kpa,
            "fill_transient_kpa": self.fill_transient_kpa,
            "equilibrium_bias_kpa": self.equilibrium_bias_kpa,
            "dt_s": self.dt_s,
            "rtf_samples": list(self.rtf_samples),
            "lockstep_samples": list(self.lockstep_samples),
        }


def blocked_fill(dt_s: float, spool: float, duration_s: float, sample_s: float = 1e-3) -> np.ndarray:
    """Chamber pressures (samples, 11, 2) of the whole robot with every mechanism blocked, sampled
    every ``sample_s`` for ``duration_s`` at a fixed spool opening (1 = fully open, 0 = centred),
    integrated with step ``dt_s``."""
    P, G = build_tables(NOMINAL, Environment())
    plant = Plant(mismatch=None, noise=False)
    S = plant.S.copy()
    P[:, K_PMIN] = P[:, K_PMAX] = S[kernel.POS]  # blocked: every DOF held where it is
    S[kernel.SPOOL] = spool
    truth = np.zeros(kernel.N_TRUTH)
    u = np.full(N_ACT, spool)
    per_sample = round(sample_s / dt_s)
    out = []
    for _ in range(round(duration_s / sample_s)):
        kernel.integrate(S, P, G, u, np.zeros(N_ACT), 0.0, per_sample, dt_s, truth)
        out.append(np.stack([S[kernel.PA], S[kernel.PB]], 1))
    return np.array(out)


def fill_bias_kpa(dt_s: float) -> tuple[float, float, float]:
    """Against the 1 us reference, kPa: (settled pressure after an open-valve fill, largest
    difference along that fill, settled pressure of the centred spool's leak equilibrium)."""
    ref = blocked_fill(REFERENCE_DT_S, 1.0, 0.3)
    got = blocked_fill(dt_s, 1.0, 0.3)
    settled = float(np.max(np.abs(got[-1] - ref[-1]))) / 1e3
    transient = float(np.max(np.abs(got - ref))) / 1e3
    ref_c = blocked_fill(REFERENCE_DT_S, 0.0, 3.0, sample_s=0.1)
    got_c = blocked_fill(dt_s, 0.0, 3.0, sample_s=0.1)
    return settled, transient, float(np.max(np.abs(got_c[-1] - ref_c[-1]))) / 1e3


Lockstep = Callable[[int, float, Callable[[str], None]], tuple[list[float], list[float]]]
"""(repeats, simulated seconds, progress) -> simulated seconds per wall second and per CPU second, one
sample per repeat: the robot's runtime ticked with the plant. The robot side supplies it
(:func:`pneuma.robot.experiments.speed.lockstep_rtf`): the plant never imports the controllers."""


def run(
    lockstep: Lockstep,
    repeats: int = 5,
    sim_seconds: float = 2.0,
    progress: Callable[[str], None] | None = None,
) -> SimBench:
    say = progress or (lambda _msg: None)
    cfg = IntegratorConfig()
    plant = Plant()
    u = np.full(N_ACT, 5.0)
    u[[0, 6, 9]] = (6.0, 5.5, 4.5)
    plant.step(u)  # compile
    rtfs, rtfs_cpu = [], []
    for k in range(repeats):
        plant.reset()
        n = round(sim_seconds / cfg.tick_s)
        t0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(n):
            plant.step(u)
        rtfs.append(sim_seconds / (time.perf_counter() - t0))
        rtfs_cpu.append(sim_seconds / (time.thread_time() - c0))
        say(f"sim_rtf run {k + 1}/{repeats}: {rtfs[-1]:.1f}x real time ({rtfs_cpu[-1]:.1f}x by CPU time)")
    steps = []
    S, P, G = plant.S.copy(), plant.P, plant.G
    truth = np.zeros(kernel.N_TRUTH)
    spool = np.zeros(N_ACT)
    for _ in range(repeats):
        n = 20000
        t0 = time.perf_counter()
        kernel.integrate(S, P, G, spool, np.zeros(N_ACT), 0.0, n, cfg.dt_s, truth)
        steps.append((time.perf_counter() - t0) / n * 1e6)
    say(f"kernel step: {statistics.median(steps):.2f} us")
    locks, locks_cpu = lockstep(repeats, sim_seconds, say)
    say("bias against the 1 us reference (takes a few seconds)...")
    fill, transient, eq = fill_bias_kpa(cfg.dt_s)
    sim_rtf = statistics.median(rtfs)
    lock_rtf = statistics.median(locks)
    return SimBench(
        sim_rtf=sim_rtf,
        sim_rtf_cpu=statistics.median(rtfs_cpu),
        lockstep_rtf=lock_rtf,
        lockstep_rtf_cpu=statistics.median(locks_cpu),
        tick_us=cfg.tick_s / lock_rtf * 1e6,
        plant_us=cfg.tick_s / sim_rtf * 1e6,
        step_us=statistics.median(steps),
        bias_kpa=max(fill, eq),
        fill_bias_kpa=fill,
        fill_transient_kpa=transient,
        equilibrium_bias_kpa=eq,
        dt_s=cfg.dt_s,
        rtf_samples=tuple(rtfs),
        lockstep_samples=tuple(locks),
    )


def main_progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
