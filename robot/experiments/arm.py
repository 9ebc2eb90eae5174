"""Seed 002 section 4: the yaw joint's fixed and variable gains, the inertia estimation, and the
pivot motion about the RCM."""

from __future__ import annotations

import math

import numpy as np
from pneuma.robot.control.arm import ArmController, YawInertiaModel
from pneuma.robot.control.inertia import fit_inertia_model, fit_step, inertia_from_response
from pneuma.robot.control.pivot import PivotServo
from pneuma.robot.experiments.rig import make_plant, run_loop
from pneuma.robot.experiments.spec import Experiment, Outcome, Param, Progress
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL
from pneuma.sim.plant import Plant
from pneuma.sim.sensors import SensorFrame

FIG10_POSES_DEG = ((0.0, 0.0), (-45.0, 30.0), (-90.0, 0.0), (-90.0, 60.0))
"""Four settings of (q1, q2) for Fig. 10 (its values are not in the text): from the largest yaw
inertia (setting 1, the slow one under fixed gain) to the smallest, a 6.6 : 1 spread."""
FIXED_KPP, FIXED_KPD = 16.0, 0.3  # seed 002 4.1-4.2
MOVE_S, SETTLE_S, RESPONSE_S = 1.0, 1.0, 2.5


def _pose(q1_deg: float, q2_deg: float) -> np.ndarray:
    return np.radians([0.0, q1_deg, q2_deg, 0.0, 0.0, 0.0])


def _yaw_steps(
    plant: Plant, ctrl: ArmController, poses: list[np.ndarray], step_rad: float, progress: Progress
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Move to each pose (smooth 1 s move), settle, step q0 by ``step_rad``; returns per pose the
    response (t from the step, encoder q0 minus its value before the step)."""
    u = np.full(11, 5.0)
    out = []
    start = plant.truth().arm_q_rad.copy()
    for i, q in enumerate(poses):
        t_log: list[float] = []
        y_log: list[float] = []

        def control(t: float, f: SensorFrame, q: np.ndarray = q, start: np.ndarray = start) -> np.ndarray:
            s = min(t / MOVE_S, 1.0)
            ref = start + (q - start) * (3 * s * s - 2 * s**3)
            if t >= MOVE_S + SETTLE_S:
                ref = ref.copy()
                ref[0] += step_rad
            u[:6] = ctrl.step(f.arm_encoder_rad, f.pressure_gauge_pa, ref)
            return u

        def record(
            t: float,
            f: SensorFrame,
            q: np.ndarray = q,
            t_log: list[float] = t_log,
            y_log: list[float] = y_log,
        ) -> None:
            if t > MOVE_S + SETTLE_S:
                t_log.append(t - (MOVE_S + SETTLE_S) - 1e-3)
                y_log.append(f.arm_encoder_rad[0] - q[0])

        def sub(frac: float, i: int = i) -> None:
            progress((i + frac) / len(poses))

        run_loop(plant, MOVE_S + SETTLE_S + RESPONSE_S, control, record, sub)
        out.append((np.array(t_log), np.array(y_log)))
        start = q.copy()
        start[0] += step_rad
    return out


def _fixed_gain_controller(plant: Plant) -> ArmController:
    ctrl = ArmController(plant.nominal, variable_yaw_gain=False)
    ctrl.Kpp[0], ctrl.Kpd[0] = FIXED_KPP, FIXED_KPD
    return ctrl


def run_yaw_gain(p: dict[str, float], progress: Progress) -> Outcome:
    """Step responses of q0 at the four poses, fixed against variable gain (4.2, Fig. 10-11)."""
    step = math.radians(p["step_deg"])
    poses = [_pose(*qq) for qq in FIG10_POSES_DEG]
    results: dict[str, list[tuple[float, float]]] = {}
    for k, (label, variable) in enumerate((("fixed", False), ("variable", True))):
        plant = make_plant()
        ctrl = ArmController(plant.nominal) if variable else _fixed_gain_controller(plant)

        def sub(frac: float, k: int = k) -> None:
            progress((k + frac) / 2)

        fits = [fit_step(t, y, step) for t, y in _yaw_steps(plant, ctrl, poses, step, sub)]
        results[label] = [(r.omega_n_rad_s / (2 * math.pi), r.zeta) for r in fits]
    wn_f = [w for w, _ in results["fixed"]]
    wn_v = [w for w, _ in results["variable"]]
    return Outcome(
        metrics={
            "omega_n_hz_fixed": wn_f,
            "zeta_fixed": [z for _, z in results["fixed"]],
            "omega_n_hz_variable": wn_v,
            "zeta_variable": [z for _, z in results["variable"]],
            "omega_n_spread_fixed": max(wn_f) / min(wn_f),
            "omega_n_spread_variable": max(wn_v) / min(wn_v),
            "poses_deg": [list(qq) for qq in FIG10_POSES_DEG],
        },
    )


def _sweep_poses() -> list[tuple[float, float]]:
    """Section 4.1: q1 from -20 to -90 deg (q2 at 65), q2 from 65 to 0 (q1 at -90), q1 from -90
    back to -20 (q2 at 0), in 10 deg steps."""
    leg1 = [(q1, 65.0) for q1 in range(-20, -91, -10)]
    leg2 = [(-90.0, q2) for q2 in (55.0, 45.0, 35.0, 25.0, 15.0, 5.0, 0.0)]
    leg3 = [(q1, 0.0) for q1 in range(-80, -19, 10)]
    return [(float(a), float(b)) for a, b in leg1 + leg2 + leg3]


HELD_OUT_EXTRA_DEG = ((-45.0, 30.0), (-30.0, 45.0), (-60.0, 20.0), (-70.0, 50.0))


def estimate_yaw_inertia(plant: Plant, step_deg: float, progress: Progress) -> YawInertiaModel:
    """Section 4.1 on ``plant``: fixed-gain q0 steps over the whole pose sweep, and eq. (26)'s
    parameters fitted to the inertias their responses give (eq. (29)-(32))."""
    step = math.radians(step_deg)
    sweep = _sweep_poses()
    poses = [_pose(*qq) for qq in sweep]
    responses = _yaw_steps(plant, _fixed_gain_controller(plant), poses, step, progress)
    measured = [inertia_from_response(fit_step(t, y, step), FIXED_KPP, FIXED_KPD) for t, y in responses]
    rad = [(math.radians(a), math.radians(b)) for a, b in sweep]
    return fit_inertia_model(rad, [m for m, _ in measured], [b for _, b in measured])


def run_inertia(p: dict[str, float], progress: Progress) -> Outcome:
    """Fixed-gain steps over the sweep; fit Table 2 on every other pose; predict the rest."""
    plant = make_plant()
    ctrl = _fixed_gain_controller(plant)
    step = math.radians(p["step_deg"])
    sweep = _sweep_poses()
    all_poses = sweep + list(HELD_OUT_EXTRA_DEG)
    responses = _yaw_steps(plant, ctrl, [_pose(*qq) for qq in all_poses], step, progress)
    measured = []
    for t, y in responses:
        measured.append(inertia_from_response(fit_step(t, y, step), FIXED_KPP, FIXED_KPD))
    fit_idx = list(range(0, len(sweep), 2))
    test_idx = [i for i in range(len(all_poses)) if i not in fit_idx]
    rad = [(math.radians(a), math.radians(b)) for a, b in all_poses]
    model = fit_inertia_model(
        [rad[i] for i in fit_idx], [measured[i][0] for i in fit_idx], [measured[i][1] for i in fit_idx]
    )
    true_arm = plant.params.arm
    rel = []
    for i in test_idx:
        true_i = am.yaw_inertia(*rad[i], true_arm)
        rel.append(abs(model.inertia(*rad[i]) - true_i) / true_i)
    table2 = YawInertiaModel.table2(NOMINAL)
    rel_table2 = [
        abs(table2.inertia(*rad[i]) - am.yaw_inertia(*rad[i], true_arm)) / am.yaw_inertia(*rad[i], true_arm)
        for i in test_idx
    ]
    names = ("I0z", "I1y", "I1z", "I1yz", "I2y", "I2z", "I2yz")
    true_theta = am.yaw_inertia_vector(true_arm)
    return Outcome(
        metrics={
            "estimated": {n: 1e3 * v for n, v in zip(names, model.theta_kg_m2, strict=True)}
            | {"B": model.B_nm_s_per_rad},
            "true": {n: 1e3 * float(v) for n, v in zip(names, true_theta, strict=True)}
            | {"B": true_arm.yaw_inertia.B_nm_s_per_rad},
            "max_rel_error": max(rel),
            "mean_rel_error": float(np.mean(rel)),
            "max_rel_error_of_table2": max(rel_table2),
        },
        series={"measured_inertia_g_m2": [1e3 * m for m, _ in measured]},
    )


def run_pivot(p: dict[str, float], progress: Progress) -> Outcome:
    """psi and theta follow 15 deg sinusoids at 0.2 Hz about the RCM (4.3, eq. (33)-(35))."""
    plant = make_plant()
    ctrl = ArmController(plant.nominal)
    rcm = pv.default_rcm(plant.nominal)
    q0 = np.array(plant.nominal.pivot.nominal_joints_rad)
    servo = PivotServo(rcm, q0, plant.nominal)
    A = math.radians(p["amplitude_deg"])
    u = np.full(11, 5.0)
    hold = 1.0
    log: dict[str, list[float]] = {
        "t_s": [],
        "psi_ref": [],
        "psi": [],
        "theta_ref": [],
        "theta": [],
        "rcm_mm": [],
    }
    refusals = []

    def ref(t: float) -> pv.PivotPose:
        s = max(t - hold, 0.0)
        w = A * math.sin(2 * math.pi * p["freq_hz"] * s)
        return pv.PivotPose(w, w, p["depth_m"], 0.0)

    def control(t: float, f: SensorFrame) -> np.ndarray:
        refusal = servo.set_pivot(ref(t))
        if refusal is not None:
            refusals.append(refusal.reason)
        u[:6] = ctrl.step(f.arm_encoder_rad, f.pressure_gauge_pa, servo.step())
        return u

    def record(t: float, f: SensorFrame) -> None:
        if t <= hold:
            return
        pose = am.forward(plant.truth().arm_q_rad, plant.params.arm)
        meas = pv.pivot_from_tip(rcm, pose.p_base_tip, pose.R_base_tip)  # eq. (34)-(35)
        r = ref(t - 1e-3)
        log["t_s"].append(t)
        log["psi_ref"].append(math.degrees(r.yaw_rad))
        log["psi"].append(math.degrees(meas.yaw_rad))
        log["theta_ref"].append(math.degrees(r.pitch_rad))
        log["theta"].append(math.degrees(meas.pitch_rad))
        log["rcm_mm"].append(1e3 * pv.rcm_error_m(rcm, pose.p_base_tip, pose.R_base_tip))

    run_loop(plant, hold + p["periods"] / p["freq_hz"], control, record, progress)
    psi, psi_r = np.array(log["psi"]), np.array(log["psi_ref"])
    th, th_r = np.array(log["theta"]), np.array(log["theta_ref"])
    return Outcome(
        metrics={
            "max_err_psi_deg": float(np.max(np.abs(psi - psi_r))),
            "max_err_theta_deg": float(np.max(np.abs(th - th_r))),
            "overshoot_psi_deg": float(max(psi.max() - psi_r.max(), psi_r.min() - psi.min(), 0.0)),
            "rcm_error_max_mm": float(max(log["rcm_mm"])),
            "refused_setpoints": len(refusals),
        },
        series={
            "t_s": log["t_s"][::10],
            "psi_ref_deg": log["psi_ref"][::10],
            "psi_deg": log["psi"][::10],
            "theta_ref_deg": log["theta_ref"][::10],
            "theta_deg": log["theta"][::10],
        },
    )


EXPERIMENTS = [
    Experiment(
        name="yaw-gain",
        seed_ref="seed 002 4.2, Fig. 10-11",
        summary="q0 step responses at four poses, fixed against variable PD gain (eq. (27)-(28))",
        params={"step_deg": Param(10.0, 1.0, 30.0, "deg", "step of q0")},
        paper={"omega_n_hz_variable": "2 Hz at every pose", "zeta_variable": "0.5 at every pose"},
        run=run_yaw_gain,
    ),
    Experiment(
        name="inertia-estimation",
        seed_ref="seed 002 4.1, eq. (29)-(32), Table 2",
        summary="fixed-gain q0 steps over the pose sweep; Table 2 fitted; I(q1, q2) predicted",
        params={"step_deg": Param(10.0, 2.0, 30.0, "deg", "step of q0")},
        paper={"estimated": "Table 2"},
        run=run_inertia,
    ),
    Experiment(
        name="pivot",
        seed_ref="seed 002 4.3, eq. (33)-(35), Fig. 12-13",
        summary="psi and theta follow 15 deg sinusoids at 0.2 Hz about the RCM",
        params={
            "amplitude_deg": Param(15.0, 1.0, 25.0, "deg", "amplitude of psi and theta"),
            "freq_hz": Param(0.2, 0.05, 1.0, "Hz", "frequency"),
            "depth_m": Param(0.10, 0.045, 0.18, "m", "insertion depth"),
            "periods": Param(2.0, 0.25, 10.0, "1", "periods to run"),
        },
        paper={"max_err_psi_deg": 2.0, "overshoot_psi_deg": 2.0},
        run=run_pivot,
        fast={"periods": 0.5},
    ),
]
