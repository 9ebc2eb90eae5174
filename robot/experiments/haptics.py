"""Seed 001 section 6: the haptic gain limit of the bilateral grasping loop, over the envelope of
:mod:`pneuma.robot.control.haptic_envelope`, and its check on the simulated plant (the robot's own
runtime teleoperated in lockstep, :func:`pneuma.robot.experiments.grasper.bilateral_run`)."""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np
from pneuma.robot.control import haptic_envelope, stability
from pneuma.robot.experiments.grasper import bilateral_run, holding_metrics
from pneuma.robot.experiments.rig import MISMATCH, mismatch_of
from pneuma.robot.experiments.spec import Experiment, Outcome, Param, Progress
from pneuma.sim.world import Mismatch, OperatorHand
from scipy import signal

HOLD_GRIP = 0.9
"""The steady grip of the stability runs: enough closure to reach the object at every opening of
the envelope (at 0.8 the jaws stop short of it at 10 deg)."""
SETTLED_SHARE = 1.0 / 3.0
"""The first third of a stability run is the grasp settling (the heavy, soft hands of the
envelope take seconds): growth and ripple are scored on the rest."""


def _hold_grasp(
    beta: float,
    duration_s: float,
    mismatch: Mismatch,
    progress: Progress,
    passivity: bool = False,
    grasp: stability.Grasp = stability.TABLE_3,
) -> dict[str, np.ndarray]:
    """The robot teleoperated, holding ``grasp``'s object at its opening with its hand gripping
    steadily (:data:`HOLD_GRIP`), at ``beta`` (also above the robot's limit: this is the check of
    that limit); the run's time series (:func:`bilateral_run`)."""
    hand = OperatorHand(
        enabled=True,
        mass_kg=grasp.hand_mass_kg,
        damping_n_s_per_m=grasp.hand_damping_n_s_per_m,
        stiffness_n_per_m=grasp.hand_stiffness_n_per_m,
    )
    log = bilateral_run(
        beta,
        grasp.opening_rad,
        duration_s,
        progress,
        stiffness_nm_per_m=grasp.object_stiffness_nm_per_m,
        grip=lambda t: HOLD_GRIP if t > 0.3 else 0.3,
        mismatch=mismatch,
        beyond_limit=True,
        passivity=passivity,
        hand=hand,
    )
    return log


GROWTH_BAND_HZ = (0.5, 20.0)
"""The band whose growth is scored: the loop's 1-3 Hz modes with room, above the heavy, soft hands'
creep toward their grip (0.2 Hz), which is not an oscillation."""


def oscillation_band(x: np.ndarray, tick_s: float = 1e-3) -> np.ndarray:
    """``x``'s :data:`GROWTH_BAND_HZ` band (zero-phase)."""
    sos = signal.butter(2, GROWTH_BAND_HZ, btype="band", fs=1.0 / tick_s, output="sos")
    return np.asarray(signal.sosfiltfilt(sos, x))


def growth_rate_per_s(band: np.ndarray, start_s: float, window_s: float = 1.0, tick_s: float = 1e-3) -> float:
    """Slope of the log of the windowed rms of an :func:`oscillation_band` from ``start_s`` on:
    > 0 grows, < 0 decays, about 0 a steady (friction) limit cycle."""
    w = round(window_s / tick_s)
    first = round(start_s / tick_s)
    rms = []
    for k in range(first, len(band) - w + 1, w):
        seg = band[k : k + w]
        rms.append(max(float(np.sqrt(np.mean(seg * seg))), 1e-12))
    times = window_s * np.arange(len(rms))
    return float(np.polyfit(times, np.log(rms), 1)[0])


OSCILLATION_FLOOR_M = 5e-6
"""An oscillation of the handle smaller than this (rms, in :data:`GROWTH_BAND_HZ`, over the run's
last second) is not one, whatever its growth rate: 2.5 times the master encoder's 2 um resolution
(seed 001 4), below what the robot itself can see. (A still grasp's nanometres have a log slope too.)"""


def final_oscillation_m(band: np.ndarray, window_s: float = 1.0, tick_s: float = 1e-3) -> float:
    """The rms of an :func:`oscillation_band` over its last ``window_s``."""
    last = band[-round(window_s / tick_s) :]
    return float(np.sqrt(np.mean(last * last)))


def grows(rate_per_s: float, final_m: float, threshold_per_s: float) -> bool:
    """An oscillation that grows: faster than the threshold, and large enough to be one."""
    return rate_per_s >= threshold_per_s and final_m >= OSCILLATION_FLOOR_M


def _scored_hold(
    beta: float, duration_s: float, mismatch: Mismatch, guarded: bool, grasp: stability.Grasp
) -> tuple[float, float, float, float]:
    """One stability run (:func:`_hold_grasp`), scored after it settled: the growth rate of x_m's
    oscillation (1/s), the true torque's ripple and its mean (mN m), x_m's oscillation at the end (m)."""
    log = _hold_grasp(beta, duration_s, mismatch, lambda _: None, passivity=guarded, grasp=grasp)
    start_s = SETTLED_SHARE * duration_s
    after = log["t_s"] > start_s
    band = oscillation_band(log["x_m"])
    return (
        growth_rate_per_s(band, start_s=start_s),
        holding_metrics(log, after)["torque_ripple_mnm"],
        1e3 * float(np.mean(log["tau_true"][after])),
        final_oscillation_m(band),
    )


def _in_workers(
    jobs: list[tuple[Any, ...]], workers: int, progress: Progress
) -> list[tuple[float, float, float, float]]:
    """:func:`_scored_hold` of each job, in ``workers`` fresh processes (the runs are independent
    and deterministic: the result is the same as in this one, which ``workers`` 1 uses)."""
    if workers <= 1:
        out = []
        for i, job in enumerate(jobs):
            out.append(_scored_hold(*job))
            progress((i + 1) / len(jobs))
        return out
    ctx = multiprocessing.get_context("spawn")  # not fork: the caller may hold threads (Zenoh, a server)
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(_scored_hold, *job) for job in jobs]
        for n, _ in enumerate(as_completed(futures), 1):
            progress(n / len(jobs))
        return [f.result() for f in futures]


BINDING = 3
"""The envelope's corners checked on the plant by default: the three of least limit (the limit is
monotone over the box, so these bound it), with Table 3's point."""


def run_stability(p: dict[str, float], progress: Progress) -> Outcome:
    """The envelope of :mod:`pneuma.robot.control.haptic_envelope`: each point's linear limit,
    and the robot's limit (the least over the margin). On the plant: at the least corner, 0.9 and
    1.1 times its own limit without the passivity guard (the model's check, as seed 001 section 6
    has it) and 2 times the robot's limit with the guard; then the robot's limit with the guard at
    the binding corners and Table 3's point (``all_points`` 1: every point), each for
    ``duration_s``. The robot accepts no beta above its limit, so those last runs are what an
    operator can reach."""
    env = haptic_envelope.envelope()
    beta_max = env.beta_max
    least = env.least
    ranked = sorted(env.points[1:], key=lambda q: q.beta_limit)
    checked = [env.points[0], *ranked[: None if p["all_points"] else BINDING]]
    runs = [
        (0.9 * least.beta_limit, False, least),
        (1.1 * least.beta_limit, False, least),
        (2.0 * beta_max, True, least),
        *((beta_max, True, q) for q in checked),
    ]
    jobs = [(beta, p["duration_s"], mismatch_of(p), guarded, point.grasp) for beta, guarded, point in runs]
    scored = _in_workers(jobs, int(p["workers"]), progress)
    rates = [r[0] for r in scored]
    held = [r[1:] for r in scored]
    threshold = p["growth_threshold_per_s"]
    at_max = rates[3:]
    growth = {q.name: r for q, r in zip(checked, at_max, strict=True)}
    ripple = {q.name: h for q, h in zip(checked, held[3:], strict=True)}
    return Outcome(
        metrics={
            "beta_max": beta_max,
            "least_limit": least.beta_limit,
            "least_at": least.name,
            "table3_limit": env.points[0].beta_limit,
            "beta_max_paper_model": stability.beta_limit(model="paper"),
            "stable_at_0_9": not grows(rates[0], held[0][2], threshold),
            "unstable_at_1_1": grows(rates[1], held[1][2], threshold),
            "growth_at_0_9_per_s": rates[0],
            "growth_at_1_1_per_s": rates[1],
            "guarded_growth_at_2_per_s": rates[2],
            "stable_at_beta_max": not any(
                grows(r, h[2], threshold) for r, h in zip(at_max, held[3:], strict=True)
            ),
            "growth_at_beta_max_per_s": max(at_max),
            "ripple_at_beta_max_mnm": max(h[0] for h in held[3:]),
        },
        table=tuple(
            {
                "point": q.name,
                "K_o N m/m": q.grasp.object_stiffness_nm_per_m,
                "open deg": math.degrees(q.grasp.opening_rad),
                "m_h kg": q.grasp.hand_mass_kg,
                "c_h N s/m": q.grasp.hand_damping_n_s_per_m,
                "k_h N/m": q.grasp.hand_stiffness_n_per_m,
                "torque mN m": 1e3 * q.grasp.torque_nm,
                "beta limit": q.beta_limit,
                "growth at beta_max /s": growth.get(q.name, "-"),
                "held mN m": ripple[q.name][1] if q.name in ripple else "-",
                "ripple mN m": ripple[q.name][0] if q.name in ripple else "-",
                "x_m osc um": 1e6 * ripple[q.name][2] if q.name in ripple else "-",
            }
            for q in env.points
        ),
    )


EXPERIMENTS = [
    Experiment(
        name="haptic-stability",
        seed_ref="seed 001 section 6, Table 3, Fig. 9",
        summary="the haptic gain limit of the linearised bilateral loop, checked on the plant",
        params={
            "duration_s": Param(30.0, 4.0, 60.0, "s", "simulated hold at each gain and point"),
            "workers": Param(
                2,
                1,
                8,
                "1",
                "processes running the plant checks side by side (the runs are independent)",
                integer=True,
            ),
            "all_points": Param(
                0,
                0,
                1,
                "1",
                f"1: check every envelope point on the plant; 0: the {BINDING} binding corners and Table 3's",
                integer=True,
            ),
            "growth_threshold_per_s": Param(
                0.01,
                0.0,
                1.0,
                "1/s",
                "envelope growth above which the loop does not settle (the slave's stick-slip keeps a "
                "small limit cycle at any gain, so the test is growth, not silence)",
            ),
            **MISMATCH,
        },
        paper={"table3_limit": 34.5, "stable_at_0_9": True, "unstable_at_1_1": True},
        run=run_stability,
        fast={"duration_s": 10.0, "workers": 1},
        # at 6 s the growth at 0.9 beta_max is the approach to its limit cycle, not yet its
        # settling: 0.004-0.017 /s over five sensor-noise draws, across the 0.01 threshold;
        # at 10 s -0.002-0.001 (and at the default 12 s)
    )
]
