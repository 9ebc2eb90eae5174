"""The RCM found automatically (seed 002 section 5 names it as the next step after 2.3's
registration at the tool tip): a hand tilts the inserted tool about the simulated trocar, the robot
fits the fulcrum of the shaft lines it saw, and the fit is scored against the trocar.

The robot's own runtime (:class:`pneuma.robot.runtime.supervisor.Supervisor`) runs in lockstep with
the plant: the tool is brought through the trocar point along the nominal pivot axis by the joint
stream, the abdominal wall is put at the trocar, then in hand-guide mode a hand holding the tool's
driving unit (outside the patient, ``grip_m`` behind the tip) steers it through cones or figures of 8
about the trocar, lets go, and the robot registers the RCM with ``register_rcm("auto")``.
"""

from __future__ import annotations

import math

import numpy as np
from pneuma.robot.experiments.arm import _noop, _sub, move_and_hold
from pneuma.robot.experiments.rig import MISMATCH, RobotRefusedError, check, plant_of, run, supervisor
from pneuma.robot.experiments.spec import Experiment, Outcome, Param, Progress
from pneuma.robot.io import SimControls
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.protocol import Mode
from pneuma.robot.runtime.supervisor import Supervisor
from pneuma.sim.plant import Plant

SETTLE_S = 0.5
"""After the move, and after the wall is put at the trocar, the arm holds this long."""
RAMP_S = 2.0
"""The hand's tilt grows from 0 to its amplitude over this long (no jerk at the start)."""
LET_GO_S = 0.5
"""After the last cycle the hand lets go and the arm holds this long before the registration."""
HAND_STIFFNESS_N_PER_M = 300.0
"""How hard the hand pulls the point it holds toward where it wants it: of the order of the
100-1000 N/m human-arm stiffness studies report for a relaxed grip."""
HAND_FORCE_MAX_N = 10.0
"""The most the hand pushes: a firm one-handed push on an instrument."""


def insert_through_trocar(
    sup: Supervisor, trocar: np.ndarray, depth_m: float, pitch_rad: float, progress: Progress
) -> np.ndarray:
    """The tool brought, by the joint stream, to pass the trocar point along the trocar's axis (the
    nominal pivot axis pitched by ``pitch_rad``, negative down) with its tip ``depth_m`` past it;
    then held, and the abdominal wall put at the trocar. Returns the shaft axis there."""
    zero = pv.pivot_from_tip(trocar, *_tip(sup, sup.p.pivot.nominal_joints_rad))
    pose = pv.PivotPose(zero.yaw_rad, zero.pitch_rad + pitch_rad, depth_m, zero.roll_rad)
    sol = pv.solve(trocar, pose, sup.p)
    if not sol.ik.reachable:
        raise RobotRefusedError(f"the tool cannot pass the trocar at {trocar}: {sol.ik.reason}")
    move_and_hold(sup, sol.ik.joints_rad, progress, SETTLE_S)
    if isinstance(sup.io, SimControls):
        sup.io.set_trocar(trocar)
    run(sup, SETTLE_S, _noop, _noop, _noop)
    return am.shaft_axis(sol.R_base_tip)


def _tip(sup: Supervisor, q_rad: np.ndarray | tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    pose = am.forward(np.asarray(q_rad, dtype=float), sup.p.arm)
    return pose.p_base_tip, pose.R_base_tip


def _axis(axis0: np.ndarray, tilt_u_rad: float, tilt_v_rad: float) -> np.ndarray:
    """The shaft direction tilted from ``axis0`` by (u, v) components, rad (u horizontal)."""
    u = np.cross(axis0, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis0, u)
    w = u * math.tan(tilt_u_rad) + v * math.tan(tilt_v_rad)
    d = axis0 + w
    return d / np.linalg.norm(d)


def guide_about_trocar(
    sup: Supervisor,
    plant: Plant,
    trocar: np.ndarray,
    axis0: np.ndarray,
    p: dict[str, float],
    progress: Progress,
) -> np.ndarray:
    """In hand-guide mode, the hand steers the point it holds through ``cycles`` cones (``pattern``
    0) or figures of 8 (1) of half-angle ``tilt_deg`` about the trocar at ``freq_hz``, then lets go.
    Returns the true shaft's distance from the trocar at each tick meanwhile, m."""
    check(sup.set_mode(Mode.HAND_GUIDE), "hand-guide mode")
    grip, depth = p["grip_m"], p["depth_m"]
    amp, w = math.radians(p["tilt_deg"]), 2 * math.pi * p["freq_hz"]
    figure8 = p["pattern"] >= 0.5
    t0 = sup.time_s
    off: list[float] = []

    def hand(t: float) -> None:
        s = t - t0
        a = amp * min(1.0, s / RAMP_S)
        tu, tv = a * math.sin(w * s), a * (math.sin(2 * w * s) if figure8 else math.cos(w * s))
        target = trocar + (depth - grip) * _axis(axis0, tu, tv)
        true = am.forward(plant.truth().arm_q_rad, plant.params.arm)
        held = true.p_base_tip - grip * am.shaft_axis(true.R_base_tip)
        f = HAND_STIFFNESS_N_PER_M * (target - held)
        n = float(np.linalg.norm(f))
        plant.set_hand_guide_force(f * min(1.0, HAND_FORCE_MAX_N / max(n, 1e-12)), grip)

    def record(_: float) -> None:
        true = am.forward(plant.truth().arm_q_rad, plant.params.arm)
        off.append(pv.rcm_error_m(trocar, true.p_base_tip, true.R_base_tip))

    run(sup, RAMP_S + p["cycles"] / p["freq_hz"], hand, record, progress)
    plant.set_hand_guide_force(np.zeros(3))
    run(sup, LET_GO_S, _noop, _noop, _noop)
    return np.array(off)


def run_rcm_detect(p: dict[str, float], progress: Progress) -> Outcome:
    """Insert through the trocar, hand-guide about it, register the RCM automatically; the fitted
    RCM's distance from the trocar, its reported uncertainty, and the robot's refusal if any."""
    plant = plant_of(p)
    sup = supervisor(plant)
    trocar = pv.default_rcm(sup.p) + np.array([p["trocar_dx_m"], p["trocar_dy_m"], p["trocar_dz_m"]])
    axis0 = insert_through_trocar(
        sup, trocar, p["depth_m"], math.radians(p["axis_pitch_deg"]), _sub(progress, 0, 4)
    )
    before = sup.register_rcm("auto")  # nothing guided yet: refused
    off = guide_about_trocar(sup, plant, trocar, axis0, p, lambda f: progress((1 + 3 * f) / 4))
    fit = sup.shaft_lines.fit()
    result = sup.register_rcm("auto")
    err = d_along = math.nan
    if fit.p_base_rcm_m is not None:
        e = fit.p_base_rcm_m - trocar
        err = float(np.linalg.norm(e))
        d_along = float(e @ axis0)
    return Outcome(
        metrics={
            "rcm_detect_error_mm": 1e3 * err,
            "rcm_detect_error_along_shaft_mm": 1e3 * d_along,
            "rcm_detect_std_mm": 1e3 * fit.std_max_m,
            "rcm_detect_residual_rms_mm": 1e3 * fit.residual_rms_m,
            "tilt_rms_deg": math.degrees(fit.tilt_rms_rad),
            "shaft_lines": fit.n_lines,
            "registered": result.ok,
            "refusal": result.reason,
            "refused_before_guiding": before.reason,
            "shaft_off_trocar_max_mm": 1e3 * float(off.max()),
            "shaft_off_trocar_rms_mm": 1e3 * float(np.sqrt(np.mean(off**2))),
        },
        series={
            "t_s": [round(k * sup.dt_s, 3) for k in range(0, off.size, 10)],
            "shaft_off_trocar_mm": (1e3 * off[::10]).tolist(),
        },
    )


OFFSET = "offset of the simulated trocar from the default RCM, base frame"
AXIS_PITCH = (
    "the trocar's axis: the nominal pivot axis pitched (down < 0). A port points down into the "
    "abdomen; about a horizontal axis the hand's cones pass near the wrist's singularity (q4 = 0), "
    "where q3 swings and the wall takes the push"
)

EXPERIMENTS = [
    Experiment(
        name="rcm-detect",
        seed_ref="seed 002 section 5 (the next step), 2.3",
        summary="hand-guided cones about the trocar; the RCM fitted to the shaft lines, against the trocar",
        params={
            "tilt_deg": Param(10.0, 2.0, 25.0, "deg", "half-angle of the hand's cones / figures of 8"),
            "freq_hz": Param(0.25, 0.05, 1.0, "Hz", "the hand's cycles per second"),
            "cycles": Param(3.0, 0.5, 10.0, "1", "cycles the hand guides"),
            "pattern": Param(0.0, 0.0, 1.0, "1", "0: cones, 1: figures of 8", integer=True),
            "depth_m": Param(0.10, 0.045, 0.18, "m", "insertion depth past the trocar"),
            "axis_pitch_deg": Param(-15.0, -18.0, 18.0, "deg", AXIS_PITCH),
            "grip_m": Param(0.35, 0.0, 0.40, "m", "where the hand holds the tool, behind its tip"),
            "trocar_dx_m": Param(0.0, -0.05, 0.05, "m", OFFSET),
            "trocar_dy_m": Param(0.0, -0.05, 0.05, "m", OFFSET),
            "trocar_dz_m": Param(0.0, -0.05, 0.05, "m", OFFSET),
            **MISMATCH,
        },
        paper={"rcm_detect_error_mm": "not measured (section 5: future work); target here 2 mm"},
        run=run_rcm_detect,
        fast={"cycles": 2.0},
    ),
]
