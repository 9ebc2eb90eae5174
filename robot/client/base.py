"""The Python client's one interface, whichever the transport (a console over HTTP, or Zenoh).

Typed methods for every command, state readers with an age limit or a wait (as the CRTK Python
client does), and ``move_pivot`` that interpolates to a pivot pose and waits until the tool is there.
A refusal raises :class:`RobotRefusedError` carrying the robot's (or the console's) reason.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, TypeVar

from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.errors import PneumaError

MOVE_RATE_HZ = 50.0
"""Setpoints per second of an interpolated move (the robot rate-limits and interpolates between)."""
ANGLE_TOLERANCE_RAD = math.radians(1.5)
DEPTH_TOLERANCE_M = 0.003
"""A move is done when the measured pivot is this close: about the arm's pivot tracking error."""


class ClientError(PneumaError):
    """The client could not do what was asked."""


class RobotRefusedError(ClientError):
    """The robot or the console refused a command; ``reason`` says why."""

    def __init__(self, command: str, reason: str, status: int | None = None) -> None:
        super().__init__(f"{command} refused: {reason}")
        self.command = command
        self.reason = reason
        self.status = status


class AccessError(ClientError):
    """The console refused the token (401) or its role (403)."""


class StaleStateError(ClientError):
    """The robot's state is older than the age asked for (or was never heard)."""


class WaitTimeoutError(ClientError):
    """A wait ran out of time before its condition held."""


def smoothstep(s: float) -> float:
    """A cosine blend 0 -> 1 with zero velocity at both ends."""
    s = min(max(s, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * s)


class Robot(ABC):
    """A robot seen by a script. Subclasses supply the transport."""

    robot_id: str

    # ---------------------------------------------------------------------------- transport
    @abstractmethod
    def command(self, verb: str, body: dict[str, Any] | None = None) -> P.OperatingState | None:
        """Send one command (a verb of ``protocol.COMMANDS``); raises RobotRefusedError."""

    @abstractmethod
    def servo_pivot(self, yaw_rad: float, pitch_rad: float, depth_m: float, roll_rad: float = 0.0) -> None:
        """Set the streamed pivot target (the robot must be ENABLED in pivot mode)."""

    @abstractmethod
    def view(self) -> P.RobotStateView:
        """The latest of everything known about the robot (no waiting, no age check)."""

    @abstractmethod
    def info(self) -> P.RobotInfo:
        """What the robot is: limits, instrument, default RCM, URDF."""

    @abstractmethod
    def take_control(self, takeover: bool = False) -> None:
        """Become the robot's commander (the console's lease, or Zenoh commander presence)."""

    @abstractmethod
    def release_control(self) -> None: ...

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------------ commands
    def enable(self) -> P.OperatingState | None:
        return self.command("enable")

    def disable(self) -> P.OperatingState | None:
        return self.command("disable")

    def pause(self) -> P.OperatingState | None:
        return self.command("pause")

    def resume(self) -> P.OperatingState | None:
        return self.command("resume")

    def estop(self) -> P.OperatingState | None:
        return self.command("estop")

    def vent(self, confirm: bool = False) -> P.OperatingState | None:
        """Exhaust every chamber (the arm falls): refused with the tool in, unless ``confirm``."""
        return self.command("vent", {"confirm": bool(confirm)})

    def home(self, wait: bool = True, timeout_s: float = 30.0) -> P.RobotStateView:
        """Move to the nominal pivot pose (in hold mode) and, with ``wait``, until it is there."""
        self.command("home")
        if not wait:
            return self.view()
        time.sleep(0.1)
        return self.wait_for(lambda v: _os(v).is_busy is False, timeout_s, "homing to finish")

    def set_mode(self, mode: P.Mode | str) -> P.OperatingState | None:
        return self.command("mode", {"mode": _enum(P.Mode, mode, "mode").value})

    def register_rcm(self, wait_still_s: float = 10.0, method: str = "tip") -> P.RobotStateView:
        """Register the RCM. ``tip``: the tool tip, retrying for up to ``wait_still_s`` while the
        robot says the tool is not still yet. ``auto``: the fulcrum of the shaft lines the robot saw
        while the inserted tool was hand-guided about its trocar (raises RobotRefusedError with the
        robot's reason, e.g. too little tilt, at once)."""
        if method not in ("tip", "auto"):
            raise ValueError(f"unknown RCM registration method {method!r}; methods: tip, auto")
        if method == "auto":
            self.command("register_rcm", {"method": "auto"})
            return self.wait_for(lambda v: v.rcm_m is not None and _os(v).rcm_registered, 5.0, "the RCM")
        deadline = time.monotonic() + wait_still_s
        while True:
            st = self.view().operating_state
            if st is not None and st.register_rcm_allowed:
                try:
                    self.command("register_rcm")
                    break
                except RobotRefusedError:
                    if time.monotonic() > deadline:
                        raise
            elif time.monotonic() > deadline:
                reason = st.register_rcm_reason if st is not None else "no state from the robot"
                raise RobotRefusedError("register_rcm", reason)
            time.sleep(0.05)
        return self.wait_for(lambda v: v.rcm_m is not None and _os(v).rcm_registered, 5.0, "the RCM")

    def set_haptic_gain(self, beta: float) -> P.OperatingState | None:
        return self.command("haptic_gain", {"beta": float(beta)})

    def grip(self, closure: float) -> P.OperatingState | None:
        return self.command("grip", {"closure": float(closure)})

    def move_forceps(self, q_rad: list[float]) -> P.OperatingState | None:
        return self.command("forceps", {"q_rad": [float(x) for x in q_rad]})

    def set_jig(self, jig: str) -> P.OperatingState | None:
        return self.command("sim_jig", {"jig": jig})

    def hand_guide_force(self, force_n: list[float]) -> P.OperatingState | None:
        return self.command("hand_guide_force", {"force": [float(x) for x in force_n]})

    # -------------------------------------------------------------------------------- state
    def state(self, max_age_s: float | None = 1.0) -> P.RobotStateView:
        """The robot's state, refused if older than ``max_age_s`` (None: any age)."""
        v = self.view()
        if v.operating_state is None or v.age_s is None:
            raise StaleStateError(f"no state heard from {self.robot_id} yet")
        if max_age_s is not None and v.age_s > max_age_s:
            raise StaleStateError(f"{self.robot_id}'s state is {v.age_s:.2f} s old (asked for {max_age_s} s)")
        return v

    def wait_for(
        self, condition: Callable[[P.RobotStateView], bool], timeout_s: float, what: str = "the condition"
    ) -> P.RobotStateView:
        """Poll the state until ``condition`` holds; WaitTimeoutError with the last state otherwise."""
        deadline = time.monotonic() + timeout_s
        while True:
            v = self.view()
            try:
                if v.operating_state is not None and condition(v):
                    return v
            except (TypeError, IndexError, AssertionError):  # a field not there yet
                pass
            if time.monotonic() > deadline:
                st = v.operating_state
                where = "no state" if st is None else f"{st.state.value} in {st.mode.value}, {st.last_event}"
                raise WaitTimeoutError(f"waited {timeout_s:g} s for {what}; the robot is {where}")
            time.sleep(0.02)

    def wait_state(self, state: P.State | str, timeout_s: float = 5.0) -> P.RobotStateView:
        target = _enum(P.State, state, "state")
        return self.wait_for(lambda v: _os(v).state == target, timeout_s, f"state {target.value}")

    # --------------------------------------------------------------------------------- pivot
    def pivot_now(self) -> list[float]:
        """Where the pivot target is (the streamed target, else the measured pivot)."""
        v = self.view()
        if v.console_target is not None:
            return list(v.console_target)
        if v.pivot_setpoint is not None:
            return list(v.pivot_setpoint)
        if v.pivot_measured is not None:
            return list(v.pivot_measured)
        raise ClientError("no pivot pose: register the RCM first")

    def move_pivot(
        self,
        yaw_rad: float,
        pitch_rad: float,
        depth_m: float,
        roll_rad: float = 0.0,
        duration_s: float = 2.0,
        wait: bool = True,
        timeout_s: float = 10.0,
    ) -> P.RobotStateView:
        """Interpolate the pivot target to the pose over ``duration_s`` (cosine profile), then wait
        until the measured pivot is within tolerance (``wait``)."""
        if not duration_s > 0:
            raise ClientError(f"duration_s must be > 0, got {duration_s}")
        # where the robot is may sit a hair outside its setpoint limits (a tip that settled 0.2 mm
        # behind the RCM just registered at it): the move starts from the nearest pose inside them
        lim = self.info().pivot_limits
        box = (lim.yaw_rad, lim.pitch_rad, lim.depth_m, lim.roll_rad)
        start = [min(max(a, lo), hi) for a, (lo, hi) in zip(self.pivot_now(), box, strict=True)]
        goal = [yaw_rad, pitch_rad, depth_m, roll_rad]
        t0 = time.monotonic()
        period = 1.0 / MOVE_RATE_HZ
        while True:
            s = (time.monotonic() - t0) / duration_s
            b = smoothstep(s)
            self.servo_pivot(*[a + (g - a) * b for a, g in zip(start, goal, strict=True)])
            if s >= 1.0:
                break
            time.sleep(period)
        if not wait:
            return self.view()

        def there(v: P.RobotStateView) -> bool:
            m = v.pivot_measured
            assert m is not None
            return (
                abs(m[0] - yaw_rad) < ANGLE_TOLERANCE_RAD
                and abs(m[1] - pitch_rad) < ANGLE_TOLERANCE_RAD
                and abs(m[2] - depth_m) < DEPTH_TOLERANCE_M
            )

        return self.wait_for(there, timeout_s, "the tool to reach the pivot pose")


E = TypeVar("E", P.Mode, P.State)


def _enum(kind: type[E], value: E | str, what: str) -> E:
    """``kind(value)``, or a ClientError naming the valid values (not a bare ValueError)."""
    try:
        return kind(value)
    except ValueError:
        valid = ", ".join(x.value for x in kind)
        raise ClientError(f"unknown {what} {value!r}; {what}s: {valid}") from None


def _os(v: P.RobotStateView) -> P.OperatingState:
    assert v.operating_state is not None
    return v.operating_state
