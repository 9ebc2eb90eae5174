"""What the supervisor reports after a tick (copies, safe to read from another thread)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control.actuation import arm_drive_effort
from pneuma.robot.control.ik_kernel import tip_pose
from pneuma.robot.io import N_VALVES
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.actuators import ACTUATOR_NAMES
from pneuma.robot.protocol import Instrument, Mode, State
from pneuma.robot.runtime.result import Result

if TYPE_CHECKING:
    from pneuma.robot.runtime.base import SupervisorBase

F64 = NDArray[np.float64]


@dataclass
class Snapshot:
    stamp: float
    """The tick's time, s on the supervisor's clock."""
    state: State
    mode: Mode
    faults: list[str]
    last_event: str
    haptic_gain: float
    haptic_gain_max: float
    instrument: Instrument
    rcm: F64 | None
    register_allowed: Result
    commanders: list[str]
    busy: bool
    """Moving to a goal: homing, or a hold setpoint still on its way (CRTK is_busy)."""
    q: F64
    """(6,) measured arm joints, rad."""
    qd: F64
    effort: F64
    q_setpoint: F64
    """(6,) the arm's joint setpoint the cascades track, rad (in pivot mode with the pivot trim)."""
    p_tip: F64
    R_tip: F64
    pivot_measured: F64 | None
    pivot_setpoint: F64 | None
    rcm_error_m: float
    forceps_q: F64
    """(3,) measured forceps motion angles (q1, q2, q3), rad."""
    forceps_q_setpoint: F64
    tip_force: F64
    tip_force_valid: NDArray[np.bool_]
    grasp_force: float
    grasp_torque_nm: float
    displayed_torque_nm: float
    grasp_x_s_m: float
    """The slave piston, measured, m (closing positive)."""
    grasp_x_sr_m: float
    """The slave piston's reference, m."""
    haptic_gain_share: float
    """The share of the haptic gain the handle displays (the passivity guard's)."""
    passivity_dissipated_j: float
    pressures: F64
    vented: bool
    """The dump valve is open (after ``vent``)."""
    valves_closed: list[str]
    """Actuators whose valves are held closed (air trapped) rather than under control."""
    generation: int
    """Incremented on every change of state, mode or faults."""


def take_snapshot(sup: SupervisorBase, register_allowed: Result, busy: bool) -> Snapshot:
    """A snapshot of ``sup`` (called under its lock)."""
    f = sup.frame
    p_tip, R_tip = tip_pose(sup.q, sup.p.arm)  # compiled: the snapshot is taken at 150 Hz
    pivot_m = pivot_s = None
    rcm_err = 0.0
    if sup.rcm is not None:
        pivot_m = pv.pivot_from_tip(sup.rcm, p_tip, R_tip).as_array()
        rcm_err = pv.rcm_error_m(sup.rcm, p_tip, R_tip)
        if sup.mode == Mode.PIVOT and sup.pivot is not None:
            pivot_s = sup.pivot.cmd.copy()
    est = sup.forceps.estimate
    pressures = f.pressure_gauge_pa.copy() if f is not None else np.zeros((N_VALVES, 2))
    x_m = f.master_encoder_m if f is not None else 0.0
    return Snapshot(
        stamp=sup.time_s,
        state=sup.state,
        mode=sup.mode,
        faults=[str(x) for x in sup.faults],
        last_event=sup.last_event,
        haptic_gain=sup.grasp.beta,
        haptic_gain_max=sup.beta_max,
        instrument=sup.instrument,
        rcm=None if sup.rcm is None else sup.rcm.copy(),
        register_allowed=register_allowed,
        commanders=sorted(sup.commanders),
        busy=busy,
        q=sup.q.copy(),
        qd=sup.qd.copy(),
        effort=arm_drive_effort(pressures, sup.p),
        q_setpoint=sup.arm.q_cmd + sup.pivot_trim.trim_rad,  # what the cascades track (pivot_trim)
        p_tip=p_tip,
        R_tip=R_tip,
        pivot_measured=pivot_m,
        pivot_setpoint=pivot_s,
        rcm_error_m=rcm_err,
        forceps_q=sup.forceps.q,
        forceps_q_setpoint=sup.forceps.q_cmd,
        tip_force=est.tip.force_n.copy(),
        tip_force_valid=est.tip.valid.copy(),
        grasp_force=float(-est.grasp_force_n),
        grasp_torque_nm=float(sup.grasp.tau_ext_nm),
        displayed_torque_nm=float(sup.grasp.displayed_torque_nm(x_m, pressures)),
        grasp_x_s_m=float(f.grasper_encoder_m) if f is not None else 0.0,
        grasp_x_sr_m=float(sup.grasp.x_sr_m),
        haptic_gain_share=float(sup.grasp.gain_share),
        passivity_dissipated_j=float(sup.grasp.dissipated_j),
        pressures=pressures,
        vented=sup.vented,
        valves_closed=[ACTUATOR_NAMES[i] for i in np.flatnonzero(sup.closed)],
        generation=sup.generation,
    )
