"""Robot.register_rcm's method (robot/client/base.py): ``auto`` sends ``{"method": "auto"}`` once
and returns when the RCM is registered, raising the robot's refusal at once; ``tip`` keeps sending
no payload; an unknown method is an error before anything is sent."""

from __future__ import annotations

from typing import Any

import pytest
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.client.base import Robot, RobotRefusedError


def _state(rcm: bool) -> P.OperatingState:
    return P.OperatingState(
        seq=0,
        stamp=0.0,
        state=P.State.ENABLED,
        is_homed=True,
        is_busy=False,
        mode=P.Mode.HAND_GUIDE,
        faults=[],
        last_event="",
        haptic_gain=1.0,
        haptic_gain_max=10.0,
        instrument=P.Instrument.WRIST_FORCEPS,
        rcm_registered=rcm,
        register_rcm_allowed=True,
        register_rcm_reason="",
        commanders=[],
        io="sim",
    )


class FakeRobot(Robot):
    """Records the commands; registers the RCM on register_rcm unless told to refuse."""

    def __init__(self, refuse: str = "") -> None:
        self.sent: list[tuple[str, dict[str, Any] | None]] = []
        self.refuse = refuse
        self.rcm: list[float] | None = None

    def command(self, verb: str, body: dict[str, Any] | None = None) -> P.OperatingState | None:
        self.sent.append((verb, body))
        if self.refuse:
            raise RobotRefusedError(verb, self.refuse, 409)
        self.rcm = [0.0, 0.7, -0.1]
        return _state(True)

    def view(self) -> P.RobotStateView:
        none: Any = None
        return P.RobotStateView(
            id="arm1", online=True, age_s=0.0, operating_state=_state(self.rcm is not None),
            arm_js=none, forceps_js=none, tool_position_m=none, rcm_m=self.rcm, pivot_measured=none,
            pivot_setpoint=none, rcm_error_m=none, tip_force_n=none, grasp_force_n=none,
            grasp_torque_nm=none, true_tip_force_n=none, lease=P.LeaseInfo(holder=None),
            console_target=none,
        )  # fmt: skip

    def servo_pivot(self, yaw_rad: float, pitch_rad: float, depth_m: float, roll_rad: float = 0.0) -> None:
        raise NotImplementedError

    def info(self) -> P.RobotInfo:
        raise NotImplementedError

    def take_control(self, takeover: bool = False) -> None:
        pass

    def release_control(self) -> None:
        pass

    def close(self) -> None:
        pass


def test_auto_sends_the_method_and_waits_for_the_rcm() -> None:
    r = FakeRobot()
    v = r.register_rcm(method="auto")
    assert r.sent == [("register_rcm", {"method": "auto"})]
    assert v.rcm_m == [0.0, 0.7, -0.1]


def test_auto_refused_raises_the_robot_reason_at_once() -> None:
    r = FakeRobot(refuse="the shaft tilted 0.3 deg rms about the trocar")
    with pytest.raises(RobotRefusedError, match=r"tilted 0\.3 deg"):
        r.register_rcm(method="auto")
    assert len(r.sent) == 1


def test_tip_sends_no_payload_and_unknown_methods_are_refused() -> None:
    r = FakeRobot()
    r.register_rcm()
    assert r.sent == [("register_rcm", None)]
    with pytest.raises(ValueError, match="tip, auto"):
        r.register_rcm(method="laser")
    assert len(r.sent) == 1
