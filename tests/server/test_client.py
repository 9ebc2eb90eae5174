"""The Python client (``pneuma.robot.client``) against a live robot, both ways: through the console's
HTTP API (the shared ``stack``, as operator alice) and straight over Zenoh (a ``pneuma robot`` of this
module's own). Typed commands change the robot's state, refusals carry the robot's reason, the state
readers refuse stale state, waits time out naming what they waited for, and ``move_pivot`` reaches the
pose. Each test leaves the stack's robot DISABLED with the lease free (``clean``)."""

from __future__ import annotations

import math
import os
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh
from conftest import ROBOT, Proc, Stack, free_port
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.client import (
    AccessError,
    ClientError,
    Robot,
    RobotRefusedError,
    StaleStateError,
    WaitTimeoutError,
    connect,
)
from pneuma.robot.client.base import ANGLE_TOLERANCE_RAD, DEPTH_TOLERANCE_M
from pneuma.robot.client.zenoh_client import ZenohRobot
from pneuma.robot.node.config import client_config
from pneuma.robot.node.credential import default_path

pytestmark = pytest.mark.timeout(300)

SCRIPT = "pytest-client"
"""The name the Zenoh client gives the robot (its commander token and its command log)."""
MOVE_TIMEOUT_S = 40.0
"""Generous: the robot's loop runs behind real time on a loaded 2-core host."""
ROBOT_ARGS = ["robot", "--id", ROBOT, "--servo-timeout-ms", "250"]


def start_robot(endpoint: str, home: str) -> Proc:
    env = dict(os.environ, PNEUMA_HOME=home, PYTHONUNBUFFERED="1")
    proc = Proc([sys.executable, "-m", "pneuma.robot.cli.main", *ROBOT_ARGS, "--listen", endpoint], env)
    try:
        proc.wait_for(": ready")
    except BaseException:
        proc.stop()
        raise
    return proc


CREDENTIALS: dict[str, Path] = {}
"""Endpoint -> the commander credential its robot issued (under its own PNEUMA_HOME)."""


def zconnect(endpoint: str) -> Robot:
    """The Zenoh client to the robot at ``endpoint``, with the robot's commander credential."""
    return connect(zenoh=endpoint, name=SCRIPT, credential=CREDENTIALS[endpoint])


@pytest.fixture(scope="module")
def zenoh_robot() -> Iterator[str]:
    """A ``pneuma robot`` (simulated IO) of this module's own on a free port: its endpoint."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with tempfile.TemporaryDirectory(prefix="pneuma-home-") as home:
        proc = start_robot(endpoint, home)
        CREDENTIALS[endpoint] = default_path(ROBOT, Path(home))
        try:
            yield endpoint
        finally:
            proc.stop()


def settle(arm: Robot) -> None:
    """Leave the robot as a test found it: DISABLED, nobody commanding."""
    try:
        st = arm.view().operating_state
        if st is not None and st.state != P.State.DISABLED:
            arm.disable()
        arm.release_control()
    finally:
        arm.close()


@pytest.fixture(params=["http", "zenoh"])
def arm(request: pytest.FixtureRequest) -> Iterator[Robot]:
    """The client, DISABLED and not yet in control: through the console as alice, or over Zenoh."""
    if request.param == "http":
        stack: Stack = request.getfixturevalue("clean")
        robot = connect(stack.base, stack.tokens["alice"], ROBOT)
    else:
        robot = zconnect(request.getfixturevalue("zenoh_robot"))
        if op(robot).state != P.State.DISABLED:
            robot.disable()
    try:
        yield robot
    finally:
        settle(robot)


def os_of(v: P.RobotStateView) -> P.OperatingState:
    assert v.operating_state is not None
    return v.operating_state


def op(arm: Robot) -> P.OperatingState:
    return os_of(arm.view())


class CommandLogWatch:
    """Every CommandLog a robot publishes while open (its own Zenoh session)."""

    def __init__(self, endpoint: str) -> None:
        self.session = zenoh.open(client_config(endpoint))
        self.logs: list[P.CommandLog] = []
        self._lock = threading.Lock()
        self._sub = self.session.declare_subscriber(P.key(ROBOT, P.COMMAND_LOG), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.logs.append(P.decode(P.CommandLog, sample.payload.to_bytes()))

    def wait_for(self, pred: Any, timeout: float = 15.0) -> P.CommandLog:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                for log in self.logs:
                    if pred(log):
                        return log
            time.sleep(0.05)
        raise AssertionError(f"no such command log within {timeout} s; seen: {self.logs[-10:]}")

    def close(self) -> None:
        self._sub.undeclare()
        self.session.close()


# ------------------------------------------------------------------------------------- connect
def test_connect_needs_a_token_and_a_console_url(stack: Stack) -> None:
    with pytest.raises(ClientError, match=r"a console needs a token \(pneuma token --role operator\)"):
        connect(stack.base)
    with pytest.raises(ClientError, match=r"expected http\(s\)://HOST:PORT"):
        connect("ftp://127.0.0.1:1", "t")
    with pytest.raises(ClientError, match="does not answer"):
        connect(f"http://127.0.0.1:{free_port()}", "t")
    with pytest.raises(ClientError, match="ghost"):
        connect(stack.base, stack.tokens["alice"], "ghost")


def test_a_zenoh_client_for_a_robot_that_is_not_there_gives_up(zenoh_robot: str) -> None:
    t0 = time.monotonic()
    with pytest.raises(ClientError, match=r"robot ghost did not answer at tcp/127\.0\.0\.1:\d+ within 1 s"):
        ZenohRobot("ghost", zenoh_robot, SCRIPT, timeout_s=1.0)
    assert time.monotonic() - t0 < 30


def test_info_says_what_the_robot_is(arm: Robot) -> None:
    info = arm.info()
    assert info.robot_id == ROBOT and info.io == "sim"
    assert info.instrument == P.Instrument.WRIST_FORCEPS
    assert info.haptic_gain_max == pytest.approx(op(arm).haptic_gain_max)
    assert len(info.default_rcm_m) == 3 and info.urdf.lstrip().startswith("<")


# ------------------------------------------------------------------------------ typed commands
def test_typed_commands_change_the_robots_state(arm: Robot) -> None:
    arm.take_control()
    gain_before = op(arm).haptic_gain
    try:
        assert arm.enable() is not None
        assert arm.wait_state("ENABLED", 10).operating_state is not None
        arm.pause()
        arm.wait_state(P.State.PAUSED, 10)
        arm.resume()
        arm.wait_state("ENABLED", 10)
        beta = round(0.5 * op(arm).haptic_gain_max, 3)
        arm.set_haptic_gain(beta)
        arm.wait_for(lambda v: abs(os_of(v).haptic_gain - beta) < 1e-9, 10, "the new gain")
        arm.set_mode("hand-guide")
        arm.wait_for(lambda v: os_of(v).mode == P.Mode.HAND_GUIDE, 10, "hand-guide")
        arm.hand_guide_force([0.0, 0.0, 0.0])
        arm.set_mode(P.Mode.HOLD)
        arm.wait_for(lambda v: os_of(v).mode == P.Mode.HOLD, 10, "hold")
        arm.set_jig("z")
        arm.set_jig("none")
        q = [math.radians(10.0), 0.0, math.radians(20.0)]
        arm.move_forceps(q)

        def there(v: P.RobotStateView) -> bool:
            assert v.forceps_js is not None
            return all(abs(a - b) < math.radians(3) for a, b in zip(v.forceps_js, q, strict=True))

        arm.wait_for(there, MOVE_TIMEOUT_S, "the forceps at (10, 0, 20) deg")
        arm.grip(0.0)
        arm.estop()
        v = arm.wait_state("FAULT", 10)
        assert v.operating_state is not None and v.operating_state.faults == ["estop"]
        arm.enable()  # an explicit enable leaves FAULT
        arm.wait_state("ENABLED", 10)
        arm.disable()
        arm.wait_state("DISABLED", 10)
    finally:
        arm.set_haptic_gain(gain_before)


def test_a_mode_or_state_not_in_the_protocol_is_a_client_error(arm: Robot) -> None:
    with pytest.raises(
        ClientError, match="unknown mode 'pivto'; modes: hold, hand-guide, pivot, teleop, joint"
    ):
        arm.set_mode("pivto")
    with pytest.raises(ClientError, match="unknown state 'ON'; states: DISABLED, ENABLED, PAUSED, FAULT"):
        arm.wait_state("ON")


def test_home_waits_until_the_robot_is_not_busy(arm: Robot) -> None:
    arm.take_control()
    arm.enable()
    v = arm.home(wait=False)
    assert v.operating_state is not None and v.operating_state.is_busy, v.operating_state
    v = arm.home(timeout_s=MOVE_TIMEOUT_S)
    assert v.operating_state is not None
    assert v.operating_state.is_busy is False and v.operating_state.is_homed
    assert v.operating_state.mode == P.Mode.HOLD


# ----------------------------------------------------------------------------------- refusals
def test_refusals_raise_with_the_robots_reason(arm: Robot) -> None:
    arm.take_control()
    with pytest.raises(RobotRefusedError) as exc:
        arm.register_rcm(wait_still_s=0.5)
    assert exc.value.command == "register_rcm"
    assert exc.value.reason == "registering the RCM needs ENABLED; the robot is DISABLED"
    with pytest.raises(RobotRefusedError) as exc:
        arm.command("register_rcm")  # straight to the robot: its own reply says the same
    assert exc.value.reason == "registering the RCM needs ENABLED; the robot is DISABLED"
    with pytest.raises(RobotRefusedError) as exc:
        arm.set_mode("pivot")
    assert exc.value.reason == "mode changes need ENABLED; the robot is DISABLED"

    arm.enable()
    st = op(arm)
    beta = 1.1 * st.haptic_gain_max
    with pytest.raises(RobotRefusedError) as exc:
        arm.set_haptic_gain(beta)
    assert exc.value.reason == (
        f"beta {beta:g} is above the stability limit {st.haptic_gain_max:.2f} of the bilateral loop "
        "(seed 001 section 6: its least over the haptic envelope, with a margin); valid: 0 to that limit"
    )
    assert op(arm).haptic_gain == st.haptic_gain

    with pytest.raises(RobotRefusedError) as exc:  # hold, not pivot: no pivot setpoints
        arm.servo_pivot(0.0, 0.0, 0.05)
    assert exc.value.reason == "pivot setpoints need ENABLED in pivot mode; the robot is ENABLED in hold"
    assert op(arm).state == P.State.ENABLED and op(arm).mode == P.Mode.HOLD


def test_the_console_refuses_without_the_lease_and_says_who_has_it(clean: Stack) -> None:
    bob = connect(clean.base, clean.tokens["bob"], ROBOT)
    alice = connect(clean.base, clean.tokens["alice"], ROBOT)
    try:
        bob.take_control()
        with pytest.raises(RobotRefusedError) as exc:
            alice.enable()
        assert exc.value.status == 409 and "bob" in exc.value.reason, exc.value.reason
        with pytest.raises(RobotRefusedError) as exc:
            alice.take_control()
        assert exc.value.status == 409 and "bob" in exc.value.reason, exc.value.reason
        alice.take_control(takeover=True)
        alice.enable()
        alice.wait_state("ENABLED", 10)
        with pytest.raises(RobotRefusedError):
            bob.disable()
        # the console checks a setpoint against the robot's limits before anything is sent
        with pytest.raises(RobotRefusedError) as exc:
            alice.servo_pivot(0.0, 0.0, 5.0)
        assert exc.value.status == 422 and exc.value.reason.startswith("pivot setpoint outside the limits")
        with pytest.raises(RobotRefusedError) as exc:
            alice.set_haptic_gain(-1.0)
        assert exc.value.status == 422 and "beta" in exc.value.reason
    finally:
        alice.close()
        bob.close()


def test_a_monitor_token_watches_but_gets_access_errors_for_commands(clean: Stack) -> None:
    carol = connect(clean.base, clean.tokens["carol"], ROBOT)
    assert carol.state(max_age_s=5.0).operating_state is not None
    assert carol.info().robot_id == ROBOT
    for call in (carol.take_control, carol.enable, carol.estop, lambda: carol.set_haptic_gain(1.0)):
        with pytest.raises(AccessError, match="carol is a monitor: monitors may watch but not command"):
            call()
    with pytest.raises(AccessError):
        carol.servo_pivot(0.0, 0.0, 0.05)
    with pytest.raises(AccessError):
        connect(clean.base, "pn_o_not-a-token", ROBOT)
    assert clean.state()["operating_state"]["state"] == "DISABLED"


# --------------------------------------------------------------------------------------- state
def test_state_refuses_state_older_than_asked(arm: Robot) -> None:
    v = arm.state(max_age_s=5.0)
    assert v.operating_state is not None and v.online and v.age_s is not None
    with pytest.raises(StaleStateError, match=r"arm1's state is \d+\.\d\d s old \(asked for 1e-09 s\)"):
        arm.state(max_age_s=1e-9)
    assert arm.state(max_age_s=None).operating_state is not None


class Unheard(Robot):
    """A robot nothing has been heard from yet: what a client shows before the first state."""

    robot_id = ROBOT

    def command(self, verb: str, body: dict[str, Any] | None = None) -> P.OperatingState | None:
        raise AssertionError("not used")

    def servo_pivot(self, yaw_rad: float, pitch_rad: float, depth_m: float, roll_rad: float = 0.0) -> None:
        raise AssertionError("not used")

    def view(self) -> P.RobotStateView:
        none: dict[str, Any] = dict.fromkeys(
            ("age_s", "operating_state", "arm_js", "forceps_js", "tool_position_m", "rcm_m"), None
        )
        none |= dict.fromkeys(("pivot_measured", "pivot_setpoint", "rcm_error_m", "tip_force_n"), None)
        none |= dict.fromkeys(
            ("grasp_force_n", "grasp_torque_nm", "true_tip_force_n", "console_target"), None
        )
        return P.RobotStateView(id=ROBOT, online=False, lease=P.LeaseInfo(holder=None), **none)

    def info(self) -> P.RobotInfo:
        raise AssertionError("not used")

    def take_control(self, takeover: bool = False) -> None:
        pass

    def release_control(self) -> None:
        pass

    def close(self) -> None:
        pass


def test_state_before_any_data_is_refused_and_waits_say_so() -> None:
    arm = Unheard()
    with pytest.raises(StaleStateError, match="no state heard from arm1 yet"):
        arm.state()
    with pytest.raises(StaleStateError, match="no state heard from arm1 yet"):
        arm.state(max_age_s=None)
    with pytest.raises(WaitTimeoutError, match=r"waited 0\.1 s for state ENABLED; the robot is no state"):
        arm.wait_state("ENABLED", 0.1)


def test_the_state_of_a_stopped_robot_goes_stale() -> None:
    """A fresh robot (no RCM yet: no pivot pose to move from), then stopped under the client."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with tempfile.TemporaryDirectory(prefix="pneuma-home-") as home:
        proc = start_robot(endpoint, home)
        CREDENTIALS[endpoint] = default_path(ROBOT, Path(home))
        try:
            arm = zconnect(endpoint)
            try:
                assert arm.state(max_age_s=5.0).online
                with pytest.raises(ClientError, match="duration_s must be > 0, got 0"):
                    arm.move_pivot(0.0, 0.0, 0.08, duration_s=0.0)
                with pytest.raises(ClientError, match="no pivot pose: register the RCM first"):
                    arm.move_pivot(0.0, 0.0, 0.08)
                proc.stop()
                time.sleep(1.5)
                with pytest.raises(
                    StaleStateError, match=r"arm1's state is \d+\.\d\d s old \(asked for 1\.0 s\)"
                ):
                    arm.state(max_age_s=1.0)
                v = arm.state(max_age_s=None)  # the last state, for who asks for any age
                assert v.operating_state is not None and not v.online and v.age_s is not None
                assert v.age_s > 1.0
                with pytest.raises(RobotRefusedError, match="robot arm1 did not answer within"):
                    arm.enable()
            finally:
                arm.close()
        finally:
            proc.stop()


def test_wait_for_times_out_naming_what_it_waited_for(arm: Robot) -> None:
    t0 = time.monotonic()
    with pytest.raises(WaitTimeoutError) as exc:
        arm.wait_for(lambda v: False, 0.3, "the moon to rise")
    assert time.monotonic() - t0 >= 0.3
    assert str(exc.value).startswith("waited 0.3 s for the moon to rise; the robot is DISABLED in hold, ")
    with pytest.raises(WaitTimeoutError, match=r"^waited 0\.3 s for state PAUSED; the robot is DISABLED"):
        arm.wait_state("PAUSED", 0.3)
    # a condition on a field the robot may not show yet (the pivot pose needs a registered RCM,
    # which an earlier test on this shared robot may or may not have left) is not met: its
    # IndexError does not escape, and a yaw past 5 rad is never reached either way
    with pytest.raises(WaitTimeoutError, match="a pivot pose"):
        arm.wait_for(lambda v: (v.pivot_measured or [])[0] > 5.0, 0.2, "a pivot pose")


# --------------------------------------------------------------------------------------- pivot
def move_pivot(arm: Robot, yaw: float, pitch: float, depth: float) -> P.RobotStateView:
    """``arm.move_pivot`` to the pose, once more if the robot's servo watchdog (250 ms) dropped it to
    hold: this shared 2-core host can stall the streaming process for that long (seen under a load
    of 11); the second try must reach the pose."""
    try:
        return arm.move_pivot(yaw, pitch, depth, duration_s=2.0, timeout_s=MOVE_TIMEOUT_S)
    except (WaitTimeoutError, RobotRefusedError):
        if op(arm).last_event != "servo_timeout":
            raise
    arm.set_mode("pivot")
    return arm.move_pivot(yaw, pitch, depth, duration_s=2.0, timeout_s=MOVE_TIMEOUT_S)


def test_move_pivot_reaches_the_pose(arm: Robot) -> None:
    """Home, register the tip as the RCM, pivot mode, then insert 80 mm and yaw 10 deg."""
    arm.take_control()
    arm.enable()
    arm.home(timeout_s=MOVE_TIMEOUT_S)
    v = arm.register_rcm(wait_still_s=MOVE_TIMEOUT_S)
    assert v.rcm_m is not None and op(arm).rcm_registered
    arm.set_mode("pivot")
    v = move_pivot(arm, 0.0, 0.0, 0.08)
    assert v.pivot_measured is not None
    assert abs(v.pivot_measured[2] - 0.08) < DEPTH_TOLERANCE_M
    yaw = math.radians(10.0)
    v = move_pivot(arm, yaw, 0.0, 0.08)
    assert v.pivot_measured is not None and v.rcm_error_m is not None
    assert abs(v.pivot_measured[0] - yaw) < ANGLE_TOLERANCE_RAD
    assert abs(v.pivot_measured[1]) < ANGLE_TOLERANCE_RAD
    assert abs(v.pivot_measured[2] - 0.08) < DEPTH_TOLERANCE_M
    assert v.rcm_error_m < 0.003
    st = op(arm)
    assert st.state == P.State.ENABLED and st.mode == P.Mode.PIVOT, st.last_event
    assert arm.pivot_now() == pytest.approx([yaw, 0.0, 0.08, 0.0])
    arm.set_mode("hold")


# --------------------------------------------------------------------------------- command log
def test_a_command_over_zenoh_carries_the_clients_name(zenoh_robot: str) -> None:
    watch = CommandLogWatch(zenoh_robot)
    try:
        with zconnect(zenoh_robot) as arm:
            arm.take_control()
            arm.wait_for(lambda v: SCRIPT in os_of(v).commanders, 10, "the commander token")
            arm.enable()
            with pytest.raises(RobotRefusedError):
                arm.set_haptic_gain(1e6)
            arm.disable()
            arm.release_control()
            arm.wait_for(lambda v: SCRIPT not in os_of(v).commanders, 10, "the token to go")
        who = f"script:{SCRIPT}"
        enable = watch.wait_for(lambda x: x.verb == "enable" and x.who == who)
        assert enable.ok and enable.reason == ""
        refused = watch.wait_for(lambda x: x.verb == "haptic_gain" and x.who == who)
        assert not refused.ok and "above the stability limit" in refused.reason
        assert refused.payload == '{"beta": 1000000.0}'
        watch.wait_for(lambda x: x.verb == "disable" and x.who == who and x.ok)
    finally:
        watch.close()


def test_a_command_through_the_console_carries_the_operators_name(clean: Stack) -> None:
    watch = CommandLogWatch(clean.zenoh_endpoint)
    try:
        arm = connect(clean.base, clean.tokens["alice"], ROBOT)
        arm.take_control()
        arm.enable()
        arm.disable()
        log = watch.wait_for(lambda x: x.verb == "enable" and x.ok)
        assert log.who == "console:alice"
    finally:
        watch.close()
