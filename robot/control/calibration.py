"""Calibration procedures run on the robot (or the plant), whose results the controllers load.

- forceps friction identification (seed 000 3.2): Coulomb terms D from slow motion, viscous C from
  fast motion, the capstan mu from the fingers' Coulomb level with the first joint bent, and the
  static (breakaway) friction from the torque each joint stood against at the slow reversals;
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
from typing import Annotated, Literal

import numpy as np
from pneuma.robot.control.arm import YawInertiaModel
from pneuma.robot.control.forceps import MAX_STATIC_RATIO, ForcepsController, ForcepsFriction
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.sim.sensors import SensorFrame
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

Step = Callable[[np.ndarray], SensorFrame]
SLOW_RAD_S = 0.3
FAST_RAD_S = 2.0
SWEEP_RAD = math.radians(35.0)
CAPSTAN_Q1_RAD = math.radians(60.0)
BREAK_DETECT_RAD = math.radians(0.2)
"""A joint stopped at a reversal has broken free once it has moved this far the new way: above the
smoothed potentiometer noise (0.1 deg trips on it), and early, before the chambers push on."""
TORQUE_SMOOTH_TICKS = 5
"""Moving average (ticks) of the torque trace the breakaway is read from: pressure noise off the peak."""
ANGLE_SMOOTH_TICKS = 20
"""...and of the angle: 0.3 mrad rms of potentiometer noise left, so that its swings over a whole
stuck spell stay under BREAK_DETECT_RAD."""


def _sweep(
    step: Step,
    frame: SensorFrame,
    ctrl: ForcepsController,
    joint: int,
    speed: float,
    q_base: np.ndarray,
    cycles: int = 2,
    breakaways: list[tuple[float, float]] | None = None,
) -> tuple[SensorFrame, list[float], list[float]]:
    """Triangle-wave the mechanical joint ``joint`` at ``speed``; return the torques and the ramp
    velocities sampled in the constant-speed middle of each ramp. With ``breakaways``, also append
    (new direction, peak torque) of each reversal: the torque the joint stood still against until
    it broke free, its static friction."""
    from pneuma.robot.model import forceps as fm

    u = np.full(11, 5.0)
    phi_base = fm.phi_from_q(q_base)
    half = SWEEP_RAD / speed  # seconds per ramp from -A to +A is 2A / speed
    period = 4.0 * half
    n = round(cycles * period / 1e-3)
    tau, vel = [], []
    trace_tau, trace_phi, reversals = [], [], []
    ph_prev = 0.0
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
        if breakaways is not None:
            trace_tau.append(float(ctrl.measured_torque(frame.pressure_gauge_pa)[joint]))
            trace_phi.append(float(ctrl.measured_phi(frame.forceps_pot_m)[joint]))
            if k > 0 and ph_prev < 0.5 <= ph:
                reversals.append((k, -1.0))  # the top: the reference turns negative
            elif k > 0 and ph < ph_prev:
                reversals.append((k, 1.0))  # the bottom: the phase wraps
        ph_prev = ph
    if breakaways is not None:
        breakaways += _breakaways(np.array(trace_tau), np.array(trace_phi), reversals, round(half / 2e-3))
    return frame, tau, vel


def _breakaways(
    tau: np.ndarray, phi: np.ndarray, reversals: list[tuple[int, float]], window: int
) -> list[tuple[float, float]]:
    """At each reversal: the largest torque the new way before the joint, from where it stopped,
    moved BREAK_DETECT_RAD the new way."""
    tau_s = np.convolve(tau, np.ones(TORQUE_SMOOTH_TICKS) / TORQUE_SMOOTH_TICKS, mode="same")
    phi_s = np.convolve(phi, np.ones(ANGLE_SMOOTH_TICKS) / ANGLE_SMOOTH_TICKS, mode="same")
    out = []
    for k, d in reversals[1:]:  # the first reversal follows the start-up
        seg = slice(k, min(k + window, len(tau)))
        along = phi_s[seg] * d
        moved = along - np.minimum.accumulate(along) > BREAK_DETECT_RAD  # from where it turned
        if moved.any():
            j = k + int(np.argmax(moved))
            out.append((d, float(tau_s[k : j + 1][np.argmax(tau_s[k : j + 1] * d)])))
    return out


def _fit_joint(
    step: Step, frame: SensorFrame, ctrl: ForcepsController, joint: int, q_base: np.ndarray
) -> tuple[SensorFrame, float, float, float]:
    """C, D and the static friction of one mechanical joint about ``q_base`` from a slow and a
    fast sweep; the static friction from the slow sweep's reversals, where the joint stops."""
    taus, vels = [], []
    breaks: list[tuple[float, float]] = []
    for speed in (SLOW_RAD_S, FAST_RAD_S):
        frame, tau, vel = _sweep(
            step, frame, ctrl, joint, speed, q_base, breakaways=breaks if speed == SLOW_RAD_S else None
        )
        taus += tau
        vels += vel
    v = np.array(vels)
    # tau = C v + D sgn(v) + b: b absorbs a constant load (rod-area imbalance, gravity)
    A = np.stack([v, np.sign(v), np.ones_like(v)], 1)
    (c, d, b), *_ = np.linalg.lstsq(A, np.array(taus), rcond=None)
    up = [t - b for dd, t in breaks if dd > 0]
    down = [b - t for dd, t in breaks if dd < 0]
    static = float(np.mean(up + down)) if up and down else float("nan")
    return frame, max(float(c), 0.0), max(float(d), 0.0), static


def identify_forceps_friction(
    step: Step, frame: SensorFrame, params: RobotParams = NOMINAL
) -> ForcepsFriction:
    """Fit tau = C phi' + D sgn(phi') per joint from slow and fast sweeps (seed 000 3.2)."""
    # Identification runs without friction compensation, as on a new instrument.
    ctrl = ForcepsController(params, friction_compensation=False)
    C, D, S = [0.0] * 3, [0.0] * 3, [1.0] * 3
    for j in range(3):
        frame, C[j], D[j], static = _fit_joint(step, frame, ctrl, j, np.zeros(3))
        if D[j] > 0 and math.isfinite(static):
            # a breakaway below the Coulomb level is noise (none); above the bound, not friction
            S[j] = min(max(static / D[j], 1.0), MAX_STATIC_RATIO)
    # Capstan factor: the fingers' Coulomb level with q1 bent, exp(2 mu |q1|) (eq. (4)).
    _, tau, vel = _sweep(step, frame, ctrl, 1, SLOW_RAD_S, np.array([CAPSTAN_Q1_RAD, 0.0, 0.0]))
    v = np.array(vel)
    t_arr = np.array(tau) - C[1] * v
    d_bent = 0.5 * float(np.mean(t_arr[v > 0]) - np.mean(t_arr[v < 0]))
    mu = math.log(max(d_bent, 1e-9) / max(D[1], 1e-9)) / (2.0 * CAPSTAN_Q1_RAD)
    return ForcepsFriction((C[0], C[1], C[2]), (D[0], D[1], D[2]), max(mu, 0.0), (S[0], S[1], S[2]))


def save_friction(f: ForcepsFriction, path: Path) -> None:
    path.write_text(json.dumps({"kind": "forceps_friction", **asdict(f)}, indent=2) + "\n")


# What a calibration may say and still be friction or inertia, not a broken file. C and D: 10 and
# 5 x the largest identified or tabled (the seals' drag puts C about 1.1 mN m s/rad; Table 1's D
# is 9 and 5 mN m); mu: e^(2 mu |q1|) at most 6.6 at 90 deg; the breakaway: MAX_STATIC_RATIO.
_C = Annotated[float, Field(ge=0.0, le=0.02, strict=True, allow_inf_nan=False)]
_D = Annotated[float, Field(ge=0.0, le=0.05, strict=True, allow_inf_nan=False)]
_MU = Annotated[float, Field(ge=0.0, le=0.6, strict=True, allow_inf_nan=False)]
_RATIO = Annotated[float, Field(ge=1.0, le=MAX_STATIC_RATIO, strict=True, allow_inf_nan=False)]
_THETA = Annotated[float, Field(ge=-10.0, le=10.0, strict=True, allow_inf_nan=False)]
"""kg m^2: Table 2's are below 0.1; a fit's may be negative."""
_B = Annotated[float, Field(ge=0.0, le=5.0, strict=True, allow_inf_nan=False)]
"""N m s/rad: Table 2 gives 0.17."""
_THREE = Field(min_length=3, max_length=3)
INERTIA_RANGE_KG_M2 = (1e-3, 2.0)
"""The yaw inertia a fitted eq. (26) may predict anywhere in the J1 and J2 ranges (Table 2 gives
26-174 g m^2): outside it, the variable gain of eq. (27) would be wrong, or positive feedback."""


class _FrictionFile(BaseModel):
    """A ``forceps_friction`` calibration file: eq. (4)'s C, D, mu and the breakaway ratios."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["forceps_friction"]
    C_nm_s_per_rad: Annotated[list[_C], _THREE]
    D_nm: Annotated[list[_D], _THREE]
    mu_1: _MU
    static_ratio_1: Annotated[list[_RATIO], _THREE] = [1.0, 1.0, 1.0]


class _InertiaFile(BaseModel):
    """A ``yaw_inertia`` calibration file: eq. (26)'s seven parameters and the yaw's B."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["yaw_inertia"]
    theta_kg_m2: Annotated[list[_THETA], Field(min_length=7, max_length=7)]
    B_nm_s_per_rad: _B

    @model_validator(mode="after")
    def _inertia_in_range(self) -> _InertiaFile:
        lim = NOMINAL.arm.limits
        model = YawInertiaModel(tuple(self.theta_kg_m2), self.B_nm_s_per_rad)
        lo, hi = INERTIA_RANGE_KG_M2
        for q1 in np.linspace(lim.q_min_rad[1], lim.q_max_rad[1], 13):
            for q2 in np.linspace(lim.q_min_rad[2], lim.q_max_rad[2], 13):
                i = model.inertia(float(q1), float(q2))
                if not lo <= i <= hi:
                    raise ValueError(
                        f"it predicts a yaw inertia of {i:.4g} kg m^2 at q1 {math.degrees(q1):.0f}, "
                        f"q2 {math.degrees(q2):.0f} deg, outside [{lo:g}, {hi:g}]"
                    )
        return self


_FILE: TypeAdapter[_FrictionFile | _InertiaFile] = TypeAdapter(
    Annotated[_FrictionFile | _InertiaFile, Field(discriminator="kind")]
)
KINDS = ("forceps_friction", "yaw_inertia")


def calibration_kind(cal: ForcepsFriction | YawInertiaModel) -> str:
    """The file ``kind`` of a calibration: one of :data:`KINDS`."""
    return "forceps_friction" if isinstance(cal, ForcepsFriction) else "yaw_inertia"


_NOT_A_CALIBRATION = {"union_tag_invalid", "union_tag_not_found", "model_attributes_type", "dict_type"}


def load_calibration(path: Path) -> ForcepsFriction | YawInertiaModel:
    """Either calibration, by the file's ``kind``; a ValueError says what is wrong with the file
    (every problem found, each with the field and the valid range)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read it ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text (a calibration is a JSON file)") from None
    try:
        doc = _FILE.validate_json(text)
    except ValidationError as exc:
        errors = exc.errors()
        if errors[0]["type"] == "json_invalid":
            raise ValueError(f"{path}: not JSON ({errors[0]['msg']})") from None
        if errors[0]["type"] in _NOT_A_CALIBRATION:
            raise ValueError(
                f"{path}: not a calibration (a JSON object whose kind is one of {', '.join(KINDS)})"
            ) from None
        problems = []
        for e in errors:
            where = ".".join(str(x) for x in e["loc"][1:])  # after the kind
            msg = e["msg"].removeprefix("Value error, ")
            problems.append(f"{where}: {msg}" if where else msg)
        raise ValueError(f"{path}: " + "; ".join(problems)) from None
    if isinstance(doc, _FrictionFile):
        c, d, r = doc.C_nm_s_per_rad, doc.D_nm, doc.static_ratio_1
        return ForcepsFriction((c[0], c[1], c[2]), (d[0], d[1], d[2]), doc.mu_1, (r[0], r[1], r[2]))
    return YawInertiaModel(tuple(doc.theta_kg_m2), doc.B_nm_s_per_rad)


def load_friction(path: Path) -> ForcepsFriction:
    cal = load_calibration(path)
    if not isinstance(cal, ForcepsFriction):
        raise ValueError(f"{path} is not a forceps friction calibration")
    return cal
