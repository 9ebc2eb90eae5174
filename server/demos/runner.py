"""Runs a scripted session's steps through the Python client; a failing step stops the session with
its reason and leaves the robot holding."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.client.base import ClientError, Robot, RobotRefusedError
from pneuma.robot.errors import PneumaError
from pneuma.server.demos import steps as S  # noqa: N812
from pneuma.server.demos.expr import compile_expr, evaluate, readings

HAND_GUIDE_K_N_PER_M = 120.0
HAND_GUIDE_I_N_PER_M_S = 150.0
HAND_GUIDE_D_N_S_PER_M = 25.0
HAND_GUIDE_MAX_N = 8.0
"""A hand that pulls the tool toward a point: spring, damper and a push that grows while the tool
sticks (the arm's static friction), never more than 8 N (a gentle hand)."""
HAND_GUIDE_I_MAX_N = 4.0
HAND_GUIDE_HZ = 20.0
SINUSOID_HZ = 50.0
"""Setpoints per second of a scripted sinusoid."""


class StepFailedError(PneumaError):
    pass


class RobotClock:
    """The robot's own time, from the stamps of its state: a scripted motion runs on it, not on the
    wall clock. A simulated robot whose loop runs behind real time (a loaded host) keeps its plant in
    its own time, where a sine scripted on the wall clock would be faster than the session asks."""

    def __init__(self) -> None:
        self._last = -math.inf

    def now(self, v: P.RobotStateView) -> float:
        """The robot's time when ``v`` was read: its last state's stamp plus that state's age (never
        going back)."""
        st = v.operating_state
        if st is None or v.age_s is None:
            raise StepFailedError("no state from the robot")
        self._last = max(self._last, st.stamp + v.age_s)
        return self._last


class SessionFailedError(PneumaError):
    def __init__(self, message: str, results: list[StepResult]) -> None:
        super().__init__(message)
        self.results = results


class Recording(Protocol):
    def start(self) -> str: ...

    def stop(self) -> str: ...


@dataclass
class StepResult:
    index: int
    do: str
    ok: bool
    seconds: float
    detail: str = ""
    metrics: dict[str, float] = field(default_factory=dict)


def describe(step: Any) -> str:
    fields = {k: v for k, v in step.model_dump().items() if k not in ("do", "note") and v is not None}
    args = ", ".join(f"{k}={v}" for k, v in fields.items())
    return f"{step.do}({args})" + (f"  -- {step.note}" if step.note else "")


class Runner:
    def __init__(
        self,
        robot: Robot,
        session: S.Session,
        out: Callable[[str], None] = print,
        recording: Recording | None = None,
    ) -> None:
        self.robot = robot
        self.session = session
        self.out = out
        self.recording = recording
        self.metrics: dict[str, float] = {}
        self.results: list[StepResult] = []

    def run(self) -> list[StepResult]:
        info = self.robot.view().operating_state
        if info is not None and info.instrument.value != self.session.instrument:
            raise SessionFailedError(
                f"{self.session.name} needs the {self.session.instrument} instrument; the robot has "
                f"{info.instrument.value}",
                [],
            )
        n = len(self.session.step)
        for i, step in enumerate(self.session.step, start=1):
            self.out(f"[{i}/{n}] {describe(step)}")
            t0 = time.monotonic()
            try:
                metrics, detail = self._do(step)
            except (ClientError, StepFailedError, KeyError, ValueError) as exc:
                why = exc.args[0] if isinstance(exc, KeyError) else str(exc)
                self.results.append(StepResult(i, step.do, False, time.monotonic() - t0, why))
                held = self._hold()
                raise SessionFailedError(
                    f"step {i}/{n} ({step.do}) failed: {why}; {held}", self.results
                ) from None
            dt = time.monotonic() - t0
            self.metrics |= metrics
            self.results.append(StepResult(i, step.do, True, dt, detail, metrics))
            extra = "  ".join(f"{k}={v:.3g}" for k, v in metrics.items())
            self.out(f"      ok ({dt:.1f} s){'  ' + detail if detail else ''}{'  ' + extra if extra else ''}")
        return self.results

    def _hold(self) -> str:
        """Leave the robot holding where it is (the safe stop of a failed session)."""
        try:
            st = self.robot.view().operating_state
            if st is not None and st.state == P.State.ENABLED and st.mode != P.Mode.HOLD:
                self.robot.set_mode("hold")
            if st is not None and st.io == "sim":
                self.robot.hand_guide_force([0.0, 0.0, 0.0])
            st = self.robot.view().operating_state
            return (
                "the robot is left holding"
                if st is None
                else f"the robot is left {st.state.value} in {st.mode.value}"
            )
        except ClientError as exc:
            return f"could not bring the robot to hold: {exc}"

    # --------------------------------------------------------------------------------- steps
    def _do(self, step: Any) -> tuple[dict[str, float], str]:
        r = self.robot
        if isinstance(step, S.Simple):
            if step.do == "take_control":
                r.take_control()
            elif step.do == "release_control":
                r.release_control()
            elif step.do == "register_rcm":
                v = r.register_rcm()
                assert v.rcm_m is not None
                return {}, "RCM at (" + ", ".join(f"{x * 1e3:.1f}" for x in v.rcm_m) + ") mm"
            else:
                getattr(r, step.do)()
            return {}, ""
        if isinstance(step, S.Home):
            r.home(timeout_s=step.timeout_s)
            return {}, ""
        if isinstance(step, S.Mode):
            r.set_mode(step.mode)
            return {}, ""
        if isinstance(step, S.Wait):
            time.sleep(step.seconds)
            return {}, ""
        if isinstance(step, S.HandGuideTo):
            return self._hand_guide(step)
        if isinstance(step, S.PivotTo):
            d = math.radians
            v = r.move_pivot(
                d(step.yaw_deg), d(step.pitch_deg), step.depth_mm / 1e3, d(step.roll_deg), step.duration_s
            )
            err = (v.rcm_error_m or 0.0) * 1e3
            return {"rcm_error_mm": err}, ""
        if isinstance(step, S.PivotSinusoid):
            return self._sinusoid(step)
        if isinstance(step, S.ForcepsTo):
            r.move_forceps([math.radians(x) for x in step.q_deg])
            time.sleep(step.settle_s)
            return {}, ""
        if isinstance(step, S.Jig):
            r.set_jig(step.jig)
            return {}, ""
        if isinstance(step, S.Grip):
            r.grip(step.closure)
            time.sleep(step.settle_s)
            return {}, ""
        if isinstance(step, S.HapticGain):
            return self._haptic(step)
        if isinstance(step, S.Assert):
            return self._assert(step)
        if isinstance(step, S.Record):
            if self.recording is None:
                raise StepFailedError("recording needs the robot's Zenoh endpoint (pneuma demo --zenoh)")
            path = self.recording.start() if step.action == "start" else self.recording.stop()
            return {}, path
        raise StepFailedError(f"no runner for step {step.do}")

    def _hand_guide(self, step: S.HandGuideTo) -> tuple[dict[str, float], str]:
        r = self.robot
        v = r.view()
        if v.operating_state is None or v.operating_state.io != "sim":
            raise StepFailedError("hand_guide_to pushes the simulated tool: it needs simulated IO")
        if step.point_m == "default_rcm":
            target = np.array(r.info().default_rcm_m)
        else:
            if len(step.point_m) != 3:
                raise StepFailedError("point_m needs three numbers (m, base frame)")
            target = np.array(step.point_m)
        r.set_mode("hand-guide")
        deadline = time.monotonic() + step.timeout_s
        last_p: np.ndarray | None = None
        inside_since: float | None = None
        period = 1.0 / HAND_GUIDE_HZ
        push = np.zeros(3)
        try:
            while True:
                v = r.view()
                if v.tool_position_m is None:
                    raise StepFailedError("no tool pose from the robot")
                p = np.array(v.tool_position_m)
                vel = np.zeros(3) if last_p is None else (p - last_p) / period
                last_p = p
                e = target - p
                dist = float(np.linalg.norm(e))
                now = time.monotonic()
                if dist < step.tolerance_m:
                    inside_since = inside_since or now
                    if now - inside_since > 0.3:
                        break
                else:
                    inside_since = None
                if now > deadline:
                    raise StepFailedError(
                        f"the tool stopped {dist * 1e3:.1f} mm from the point after {step.timeout_s:g} s"
                    )
                push = np.clip(
                    push + HAND_GUIDE_I_N_PER_M_S * e * period, -HAND_GUIDE_I_MAX_N, HAND_GUIDE_I_MAX_N
                )
                f = HAND_GUIDE_K_N_PER_M * e + push - HAND_GUIDE_D_N_S_PER_M * vel
                norm = float(np.linalg.norm(f))
                if norm > HAND_GUIDE_MAX_N:
                    f *= HAND_GUIDE_MAX_N / norm
                r.hand_guide_force([float(x) for x in f])
                time.sleep(period)
        finally:
            r.hand_guide_force([0.0, 0.0, 0.0])
        r.set_mode("hold")
        return {"hand_guide_error_mm": dist * 1e3}, ""

    def _sinusoid(self, step: S.PivotSinusoid) -> tuple[dict[str, float], str]:
        r = self.robot
        center = r.pivot_now()
        axis = 0 if step.axis == "yaw" else 1
        amp = math.radians(step.amplitude_deg)
        duration = step.cycles / step.freq_hz
        period = 1.0 / SINUSOID_HZ
        clock = RobotClock()
        t0 = clock.now(r.view())
        max_err = max_rcm = 0.0
        while True:
            v = r.view()
            t = clock.now(v) - t0
            if t >= duration:
                break
            target = list(center)
            target[axis] = center[axis] + amp * math.sin(2 * math.pi * step.freq_hz * t)
            r.servo_pivot(*target)
            if v.pivot_measured is not None and v.pivot_setpoint is not None and t > 0.5:
                # the robot's own setpoint against its measurement: the tracking of seed 002 4.3
                max_err = max(max_err, abs(v.pivot_setpoint[axis] - v.pivot_measured[axis]))
                max_rcm = max(max_rcm, v.rcm_error_m or 0.0)
            st = v.operating_state
            if st is None or st.mode != P.Mode.PIVOT:
                raise StepFailedError(f"the robot left pivot mode ({st.last_event if st else 'no state'})")
            time.sleep(period)
        r.move_pivot(*center, duration_s=1.0)
        metrics = {
            "sinusoid_max_error_deg": math.degrees(max_err),
            "sinusoid_rcm_error_max_mm": max_rcm * 1e3,
        }
        if step.max_error_deg is not None and metrics["sinusoid_max_error_deg"] > step.max_error_deg:
            raise StepFailedError(
                f"pivot tracking error reached {metrics['sinusoid_max_error_deg']:.2f} deg "
                f"(allowed {step.max_error_deg:g})"
            )
        return metrics, ""

    def _haptic(self, step: S.HapticGain) -> tuple[dict[str, float], str]:
        st = self.robot.view().operating_state
        if step.beta is None and step.times_limit is None:
            raise StepFailedError("haptic_gain needs beta or times_limit")
        if step.beta is not None:
            beta = step.beta
        else:
            assert step.times_limit is not None and st is not None
            beta = step.times_limit * st.haptic_gain_max
        try:
            self.robot.set_haptic_gain(beta)
        except RobotRefusedError as exc:
            if step.expect == "refused":
                return {"refused_beta": beta}, f"refused as expected: {exc.reason}"
            raise
        if step.expect == "refused":
            raise StepFailedError(f"beta {beta:g} was accepted; the session expected a refusal")
        return {"haptic_gain": beta}, ""

    def _assert(self, step: S.Assert) -> tuple[dict[str, float], str]:
        tree = compile_expr(step.that)
        deadline = time.monotonic() + step.within_s
        while True:
            names = readings(self.robot.view()) | self.metrics
            try:
                ok = bool(evaluate(tree, names))
                missing = ""
            except KeyError as exc:
                ok, missing = False, str(exc.args[0])
            except (TypeError, ArithmeticError) as exc:  # e.g. a division by a reading that is 0 now
                ok, missing = False, f"cannot evaluate it now: {exc}"
            if ok:
                shown = {k: v for k, v in names.items() if k in step.that and isinstance(v, float)}
                return {}, ", ".join(f"{k}={v:.3g}" for k, v in shown.items())
            if time.monotonic() >= deadline:
                shown = {k: v for k, v in names.items() if k in step.that}
                why = missing or ", ".join(
                    f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in shown.items()
                )
                raise StepFailedError(f"{step.that} does not hold ({why})")
            time.sleep(0.05)
