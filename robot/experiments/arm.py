"""Seed 002 section 4: the yaw joint's fixed and variable gains, the inertia estimation, and the
pivot motion about the RCM.

Each runs the robot's own runtime (:class:`pneuma.robot.runtime.supervisor.Supervisor`) in lockstep
with the plant, driven as the robot is driven: pose moves and yaw steps through its joint stream
(``servo_arm_jp`` in joint mode), the pivot through the RCM it registers and its pivot stream
(``servo_pivot`` in pivot mode). The measurements are the robot's encoders or the plant's truth.
"""

from __future__ import annotations

import math

import numpy as np
from pneuma.robot.control.arm import YawInertiaModel
from pneuma.robot.control.config import ControllerConfig
from pneuma.robot.control.inertia import fit_inertia_model, fit_step, inertia_from_response
from pneuma.robot.experiments.rig import MISMATCH, RobotRefusedError, check, plant_of, run, supervisor
from pneuma.robot.experiments.spec import Experiment, Outcome, Param, Progress
from pneuma.robot.io import SimControls
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.protocol import Mode
from pneuma.robot.runtime.supervisor import Supervisor
from pneuma.sim.plant import Plant

FIG10_POSES_DEG = ((0.0, 0.0), (-45.0, 30.0), (-90.0, 0.0), (-90.0, 60.0))
"""Four settings of (q1, q2) for Fig. 10 (its values are not in the text): from the largest yaw
inertia (setting 1, the slow one under fixed gain) to the smallest, a 6.6 : 1 spread."""
FIXED_KPP = NOMINAL.gains.arm.Kpp_nm_per_rad[0]
FIXED_KPD = NOMINAL.gains.arm.Kpd_nm_s_per_rad[0]
"""Seed 002 4.1-4.2's fixed yaw gain (K_pp = 16, K_pd = 0.3): Table 1's, the one the robot runs
with ``ControllerConfig(variable_yaw_gain=False)``."""
FIXED_GAIN = ControllerConfig(variable_yaw_gain=False)
MOVE_S, SETTLE_S, RESPONSE_S = 1.0, 1.0, 2.5
"""A pose move takes at least MOVE_S (longer where the joints' speed or acceleration limits need
it), the arm settles SETTLE_S, then the q0 step's response is recorded for RESPONSE_S."""
STEP_MAX_DEG = math.degrees(NOMINAL.safety.arm_servo_jump_max_rad)
"""The largest q0 step the robot's joint stream takes as one setpoint (the tracking-error threshold)."""


def _pose(q1_deg: float, q2_deg: float) -> np.ndarray:
    return np.radians([0.0, q1_deg, q2_deg, 0.0, 0.0, 0.0])


def _move_time_s(sup: Supervisor, start: np.ndarray, goal: np.ndarray, minimum_s: float = MOVE_S) -> float:
    """How long a smooth (3 s^2 - 2 s^3) joint move from ``start`` to ``goal`` takes to stay within
    the joints' speed and acceleration limits (its peaks: 1.5 and 6 times the distance over T,
    T^2), at least ``minimum_s``. (The joint stream is a direct servo: it limits no speed.)"""
    lim = sup.p.arm.limits
    d = np.abs(goal - start)
    t_speed = float(np.max(1.5 * d / np.asarray(lim.qd_max_rad_s)))
    t_accel = float(np.max(np.sqrt(6.0 * d / np.asarray(lim.qdd_max_rad_s2))))
    return max(minimum_s, t_speed, t_accel)


def _smooth(start: np.ndarray, goal: np.ndarray, s: float) -> np.ndarray:
    s = min(max(s, 0.0), 1.0)
    return start + (goal - start) * (3 * s * s - 2 * s**3)


def _servo(sup: Supervisor, q_rad: np.ndarray) -> None:
    check(sup.servo_arm_jp(q_rad), "an arm joint setpoint")


def _sub(progress: Progress, i: int, n: int) -> Progress:
    return lambda frac: progress((i + frac) / n)


def _yaw_step(
    sup: Supervisor, start: np.ndarray, q: np.ndarray, step_rad: float, progress: Progress
) -> tuple[np.ndarray, np.ndarray]:
    """From the joint setpoint ``start``: a smooth move to ``q``, a settle, then q0 stepped by
    ``step_rad``, all through the joint stream. Returns the response: t from the step (s) and the
    encoder's q0 minus ``q[0]`` (rad)."""
    move_s = _move_time_s(sup, start, q)
    n_step = round((move_s + SETTLE_S) / sup.dt_s)
    k0 = round(sup.time_s / sup.dt_s) + 1  # the first tick of the run
    stepped = q.copy()
    stepped[0] += step_rad
    t_log: list[float] = []
    y_log: list[float] = []

    def stream(t: float) -> None:
        k = round(t / sup.dt_s) - k0  # ticks since the move began
        _servo(sup, stepped if k >= n_step else _smooth(start, q, k * sup.dt_s / move_s))

    def record(t: float) -> None:
        k = round(t / sup.dt_s) - k0
        if k >= n_step:
            t_log.append((k - n_step) * sup.dt_s)
            y_log.append(sup.q[0] - q[0])

    run(sup, move_s + SETTLE_S + RESPONSE_S, stream, record, progress)
    return np.array(t_log), np.array(y_log)


def _yaw_steps(
    sup: Supervisor, poses: list[np.ndarray], step_rad: float, progress: Progress
) -> list[tuple[np.ndarray, np.ndarray]]:
    """In joint mode, at each pose in turn: move there, settle, step q0 by ``step_rad``
    (:func:`_yaw_step`); the responses, pose by pose."""
    check(sup.set_mode(Mode.JOINT), "joint mode")
    out = []
    start = sup.arm.q_cmd.copy()
    for i, q in enumerate(poses):
        out.append(_yaw_step(sup, start, q, step_rad, _sub(progress, i, len(poses))))
        start = q.copy()
        start[0] += step_rad
    return out


def _steps_on(
    plant: Plant, config: ControllerConfig, poses: list[np.ndarray], step_rad: float, progress: Progress
) -> list[tuple[np.ndarray, np.ndarray]]:
    return _yaw_steps(supervisor(plant, config=config), poses, step_rad, progress)


def run_yaw_gain(p: dict[str, float], progress: Progress) -> Outcome:
    """Step responses of q0 at the four poses, fixed against variable gain (4.2, Fig. 10-11)."""
    step = math.radians(p["step_deg"])
    poses = [_pose(*qq) for qq in FIG10_POSES_DEG]
    results: dict[str, list[tuple[float, float]]] = {}
    for k, (label, config) in enumerate((("fixed", FIXED_GAIN), ("variable", ControllerConfig()))):
        plant = plant_of(p)
        fits = [fit_step(t, y, step) for t, y in _steps_on(plant, config, poses, step, _sub(progress, k, 2))]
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


def _measured_inertias(
    plant: Plant, poses_deg: list[tuple[float, float]], step: float, progress: Progress
) -> list[tuple[float, float]]:
    """Fixed-gain q0 steps at each pose; (I, B) from each response (eq. (29)-(32))."""
    responses = _steps_on(plant, FIXED_GAIN, [_pose(*qq) for qq in poses_deg], step, progress)
    g = plant.nominal.gains.arm
    kpp, kpd = g.Kpp_nm_per_rad[0], g.Kpd_nm_s_per_rad[0]
    return [inertia_from_response(fit_step(t, y, step), kpp, kpd) for t, y in responses]


def estimate_yaw_inertia(plant: Plant, step_deg: float, progress: Progress) -> YawInertiaModel:
    """Section 4.1 on ``plant``, run by the robot: fixed-gain q0 steps over the whole pose sweep,
    and eq. (26)'s parameters fitted to the inertias their responses give (eq. (29)-(32))."""
    sweep = _sweep_poses()
    measured = _measured_inertias(plant, sweep, math.radians(step_deg), progress)
    rad = [(math.radians(a), math.radians(b)) for a, b in sweep]
    return fit_inertia_model(rad, [m for m, _ in measured], [b for _, b in measured])


def run_inertia(p: dict[str, float], progress: Progress) -> Outcome:
    """Fixed-gain steps over the sweep; fit Table 2 on every other pose; predict the rest."""
    plant = plant_of(p)
    sweep = _sweep_poses()
    all_poses = sweep + list(HELD_OUT_EXTRA_DEG)
    measured = _measured_inertias(plant, all_poses, math.radians(p["step_deg"]), progress)
    fit_idx = list(range(0, len(sweep), 2))
    test_idx = [i for i in range(len(all_poses)) if i not in fit_idx]
    rad = [(math.radians(a), math.radians(b)) for a, b in all_poses]
    model = fit_inertia_model(
        [rad[i] for i in fit_idx], [measured[i][0] for i in fit_idx], [measured[i][1] for i in fit_idx]
    )
    true_arm = plant.params.arm
    table2 = YawInertiaModel.table2(plant.nominal)
    rel, rel_table2 = [], []
    for i in test_idx:
        true_i = am.yaw_inertia(*rad[i], true_arm)
        rel.append(abs(model.inertia(*rad[i]) - true_i) / true_i)
        rel_table2.append(abs(table2.inertia(*rad[i]) - true_i) / true_i)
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


INSERT_SETTLE_S = 1.0
"""After the insertion reaches its depth, the arm holds this long before the sinusoids start."""
START_UP_S = 1.0
"""The sinusoids start at full speed; their first second (the start-up transient) is scored apart."""


def move_and_hold(
    sup: Supervisor, q_goal: np.ndarray, progress: Progress, settle_s: float = SETTLE_S
) -> None:
    """The arm brought through its joint stream to ``q_goal`` (a smooth move within the joints'
    speed and acceleration limits), ``settle_s`` more in joint mode, then hold mode."""
    check(sup.set_mode(Mode.JOINT), "joint mode")
    start = sup.arm.q_cmd.copy()
    move_s = _move_time_s(sup, start, q_goal)
    t0 = sup.time_s
    run(
        sup,
        move_s + settle_s,
        lambda t: _servo(sup, _smooth(start, q_goal, (t - t0) / move_s)),
        _noop,
        progress,
    )
    check(sup.set_mode(Mode.HOLD), "hold mode")


def _register_at_trocar(sup: Supervisor, progress: Progress) -> np.ndarray:
    """Seed 002 2.3: the tool tip brought to the trocar point and registered as the RCM there. The
    trocar is :func:`pivot.default_rcm` (where the shaft of the nominal pivot pose enters); the arm
    moves through its joint stream to the pose with the tip there and the shaft along the nominal
    axis, holds still, and the robot registers its tip. Returns the joints of that pose."""
    trocar = pv.default_rcm(sup.p)
    zero = pv.pivot_from_tip(trocar, *_tip(sup.p.pivot.nominal_joints_rad, sup))
    sol = pv.solve(trocar, pv.PivotPose(zero.yaw_rad, zero.pitch_rad, 0.0, zero.roll_rad), sup.p)
    if not sol.ik.reachable:
        raise RobotRefusedError(f"the tip cannot reach the trocar point: {sol.ik.reason}")
    q_at = sol.ik.joints_rad
    move_and_hold(sup, q_at, progress)
    deadline_s = sup.time_s + 3.0
    while not sup.register_allowed().ok and sup.time_s < deadline_s:
        run(sup, sup.dt_s, _noop, _noop, _noop)
    check(sup.register_rcm(), "registering the RCM")
    return q_at


def _tip(q_rad: np.ndarray | tuple[float, ...], sup: Supervisor) -> tuple[np.ndarray, np.ndarray]:
    pose = am.forward(np.asarray(q_rad, dtype=float), sup.p.arm)
    return pose.p_base_tip, pose.R_base_tip


def _noop(_: float) -> None:
    pass


def run_pivot(p: dict[str, float], progress: Progress) -> Outcome:
    """psi and theta follow 15 deg sinusoids at 0.2 Hz about the RCM (4.3, eq. (33)-(35)): the
    robot registers the RCM at the trocar, inserts the tool to the depth in pivot mode, then
    follows the sinusoids streamed to its pivot stream."""
    plant = plant_of(p)
    sup = supervisor(plant)
    _register_at_trocar(sup, _sub(progress, 0, 4))
    assert sup.rcm is not None
    rcm = sup.rcm.copy()
    # the experiment's environment stays the plant's: no abdominal wall at the registered trocar
    if isinstance(sup.io, SimControls):
        sup.io.set_trocar(None)
    check(sup.set_mode(Mode.PIVOT), "pivot mode")
    sup.take_events()
    depth = p["depth_m"]
    insert_s = depth / sup.s.insertion_rate_m_s + INSERT_SETTLE_S
    run(
        sup,
        insert_s,
        lambda t: check(sup.servo_pivot(np.array([0.0, 0.0, depth, 0.0])), "insertion"),
        _noop,
        _sub(progress, 1, 4),
    )
    events = sup.take_events()

    A = math.radians(p["amplitude_deg"])
    t0 = sup.time_s

    def ref(t: float) -> pv.PivotPose:
        w = A * math.sin(2 * math.pi * p["freq_hz"] * (t - t0 - sup.dt_s))
        return pv.PivotPose(w, w, depth, 0.0)

    log: dict[str, list[float]] = {k: [] for k in ("t_s", "psi_ref", "psi", "theta_ref", "theta", "rcm_mm")}

    def stream(t: float) -> None:
        check(sup.servo_pivot(ref(t).as_array()), "a pivot setpoint")

    def record(t: float) -> None:
        pose = am.forward(plant.truth().arm_q_rad, plant.params.arm)
        meas = pv.pivot_from_tip(rcm, pose.p_base_tip, pose.R_base_tip)  # eq. (34)-(35)
        r = ref(t)
        log["t_s"].append(t - t0)
        log["psi_ref"].append(math.degrees(r.yaw_rad))
        log["psi"].append(math.degrees(meas.yaw_rad))
        log["theta_ref"].append(math.degrees(r.pitch_rad))
        log["theta"].append(math.degrees(meas.pitch_rad))
        log["rcm_mm"].append(1e3 * pv.rcm_error_m(rcm, pose.p_base_tip, pose.R_base_tip))

    run(sup, p["periods"] / p["freq_hz"], stream, record, lambda f: progress((2 + 2 * f) / 4))
    events += sup.take_events()
    refused = [d for k, d in events if k == "setpoint_refused"]
    t_s = np.array(log["t_s"])
    psi, psi_r = np.array(log["psi"]), np.array(log["psi_ref"])
    th, th_r = np.array(log["theta"]), np.array(log["theta_ref"])
    rcm_mm = np.array(log["rcm_mm"])
    steady = t_s > START_UP_S
    return Outcome(
        metrics={
            "max_err_psi_deg": float(np.max(np.abs(psi - psi_r))),
            "max_err_theta_deg": float(np.max(np.abs(th - th_r))),
            "overshoot_psi_deg": float(max(psi.max() - psi_r.max(), psi_r.min() - psi.min(), 0.0)),
            "rcm_error_max_mm": float(rcm_mm[steady].max()) if steady.any() else math.nan,
            "rcm_error_rms_mm": float(np.sqrt(np.mean(rcm_mm[steady] ** 2))) if steady.any() else math.nan,
            "rcm_error_startup_max_mm": float(rcm_mm[~steady].max()),
            "rcm_registered_offset_mm": 1e3 * float(np.linalg.norm(rcm - pv.default_rcm(plant.nominal))),
            "refused_setpoints": len(refused),
        },
        series={
            "t_s": log["t_s"][::10],
            "psi_ref_deg": log["psi_ref"][::10],
            "psi_deg": log["psi"][::10],
            "theta_ref_deg": log["theta_ref"][::10],
            "theta_deg": log["theta"][::10],
            "rcm_error_mm": log["rcm_mm"][::10],
        },
    )


STEP = Param(10.0, 1.0, STEP_MAX_DEG, "deg", "step of q0 (at most one joint-stream setpoint's jump)")

EXPERIMENTS = [
    Experiment(
        name="yaw-gain",
        seed_ref="seed 002 4.2, Fig. 10-11",
        summary="q0 step responses at four poses, fixed against variable PD gain (eq. (27)-(28))",
        params={"step_deg": STEP, **MISMATCH},
        paper={"omega_n_hz_variable": "2 Hz at every pose", "zeta_variable": "0.5 at every pose"},
        run=run_yaw_gain,
    ),
    Experiment(
        name="inertia-estimation",
        seed_ref="seed 002 4.1, eq. (29)-(32), Table 2",
        summary="fixed-gain q0 steps over the pose sweep; Table 2 fitted; I(q1, q2) predicted",
        params={"step_deg": Param(10.0, 2.0, STEP_MAX_DEG, "deg", STEP.help), **MISMATCH},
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
            **MISMATCH,
        },
        paper={"max_err_psi_deg": 2.0, "overshoot_psi_deg": 2.0},
        run=run_pivot,
        fast={"periods": 0.5},
    ),
]
