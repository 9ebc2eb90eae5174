"""Scripted sessions without a robot: the step models of ``demos/steps.py`` (every shipped session
validates; a wrong file is refused with the step's number and what is valid), the assertion
language of ``demos/expr.py`` (what it accepts, what it refuses, the readings it names) and the
runner's assert steps over a robot that only shows a state."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.client.base import Robot
from pneuma.robot.errors import ParameterError
from pneuma.server.demos import steps as S  # noqa: N812
from pneuma.server.demos.catalog import SESSIONS_DIR, resolve, shipped
from pneuma.server.demos.expr import compile_expr, evaluate, readings
from pneuma.server.demos.runner import RobotClock, Runner, SessionFailedError, StepFailedError

HEAD = 'name = "t"\nsummary = "a test session"\n\n[[step]]\ndo = "take_control"\n\n[[step]]\n'
"""A valid start: the step under test is step 2."""


def session_file(tmp_path: Path, body: str, head: str = HEAD) -> Path:
    p = tmp_path / "session.toml"
    p.write_text(head + body)
    return p


def refusal(tmp_path: Path, body: str, head: str = HEAD) -> str:
    path = session_file(tmp_path, body, head)
    with pytest.raises(ParameterError) as exc:
        S.load_session(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: "), msg
    return msg.removeprefix(f"{path}: ")


# --------------------------------------------------------------------------------- shipped sessions
def test_the_three_sessions_are_shipped() -> None:
    assert set(shipped()) == {"pivot-tour", "force-sensing", "haptic-grasp"}
    assert all(p.parent == SESSIONS_DIR for p in shipped().values())


@pytest.mark.parametrize("name", sorted(shipped()))
def test_every_shipped_session_validates(name: str) -> None:
    session = S.load_session(resolve(name))
    assert session.name == name
    assert session.summary
    assert session.step[0].do == "take_control"
    assert session.step[-1].do == "release_control"
    for step in session.step:
        if isinstance(step, S.Assert):
            compile_expr(step.that)
    assert session.instrument == ("grasper" if name == "haptic-grasp" else "wrist-forceps")


def test_resolve_takes_a_file_and_refuses_an_unknown_name(tmp_path: Path) -> None:
    assert resolve(str(tmp_path / "x.toml")) == tmp_path / "x.toml"
    with pytest.raises(ParameterError, match="no session 'nope'; shipped: force-sensing, haptic-grasp"):
        resolve("nope")


def test_step_defaults_and_types(tmp_path: Path) -> None:
    body = (
        'do = "pivot_to"\nyaw_deg = 10\npitch_deg = -5\ndepth_mm = 80\n\n'
        '[[step]]\ndo = "hand_guide_to"\n\n'
        '[[step]]\ndo = "hand_guide_to"\npoint_m = [0.0, 0.7, -0.1]\n\n'
        '[[step]]\ndo = "haptic_gain"\ntimes_limit = 1.1\nexpect = "refused"\n'
    )
    s = S.load_session(session_file(tmp_path, body))
    assert s.instrument == "wrist-forceps"
    pivot, guide, guide_to, gain = s.step[1:]
    assert isinstance(pivot, S.PivotTo) and pivot.duration_s == 2.0 and pivot.roll_deg == 0.0
    assert isinstance(guide, S.HandGuideTo) and guide.point_m == "default_rcm"
    assert isinstance(guide_to, S.HandGuideTo) and guide_to.point_m == [0.0, 0.7, -0.1]
    assert isinstance(gain, S.HapticGain) and gain.beta is None and gain.times_limit == 1.1


# ---------------------------------------------------------------------------------- refusals
def test_an_unknown_step_is_refused_with_its_number_and_the_valid_steps(tmp_path: Path) -> None:
    msg = refusal(tmp_path, 'do = "fly"\n')
    assert msg.startswith("step 2: unknown step; steps: assert, disable, enable"), msg
    for name in S.STEP_NAMES:
        assert name in msg


def test_a_step_without_do_is_refused_with_its_number(tmp_path: Path) -> None:
    msg = refusal(tmp_path, 'mode = "hold"\n')
    assert msg.startswith("step 2: the step has no do (what to do); steps: assert,"), msg


def test_a_missing_field_is_refused(tmp_path: Path) -> None:
    msg = refusal(tmp_path, 'do = "pivot_to"\nyaw_deg = 0\npitch_deg = 0\n')
    assert msg == "step 2.depth_mm: Field required"


def test_an_extra_field_is_refused(tmp_path: Path) -> None:
    msg = refusal(tmp_path, 'do = "enable"\nspeed = 3\n')
    assert msg == "step 2.speed: Extra inputs are not permitted"


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        (
            'do = "pivot_sinusoid"\naxis = "yaw"\namplitude_deg = 90\nfreq_hz = 0.2\ncycles = 2\n',
            "step 2.amplitude_deg: Input should be less than or equal to 45",
        ),
        ('do = "wait"\nseconds = 0\n', "step 2.seconds: Input should be greater than 0"),
        ('do = "grip"\nclosure = 1.5\n', "step 2.closure: Input should be less than or equal to 1"),
        (
            'do = "pivot_to"\nyaw_deg = 0\npitch_deg = 0\ndepth_mm = -1\n',
            "step 2.depth_mm: Input should be greater than or equal to 0",
        ),
        ('do = "home"\ntimeout_s = 600\n', "step 2.timeout_s: Input should be less than or equal to 120"),
        (
            'do = "mode"\nmode = "fly"\n',
            "step 2.mode: Input should be 'hold', 'hand-guide', 'pivot' or 'teleop'",
        ),
        (
            'do = "forceps_to"\nq_deg = [0, 0]\n',
            "step 2.q_deg: List should have at least 3 items after validation, not 2",
        ),
        (
            'do = "wait"\nseconds = "long"\n',
            "step 2.seconds: Input should be a valid number, unable to parse string as a number",
        ),
        ('do = "jig"\njig = "x"\n', "step 2.jig: Input should be 'none', 'z', 'y' or 'grasp'"),
    ],
)
def test_an_out_of_range_or_mistyped_value_is_refused(tmp_path: Path, body: str, expected: str) -> None:
    assert refusal(tmp_path, body) == expected


def test_a_hand_guide_point_needs_three_numbers(tmp_path: Path) -> None:
    msg = refusal(tmp_path, 'do = "hand_guide_to"\npoint_m = [0.1, 0.2]\n')
    assert msg.startswith("step 2.point_m"), msg
    assert "at least 3 items" in msg and "'default_rcm'" in msg


@pytest.mark.parametrize("gains", ["", "beta = 3\ntimes_limit = 0.5\n"])
def test_a_haptic_gain_step_needs_exactly_one_gain(tmp_path: Path, gains: str) -> None:
    msg = refusal(tmp_path, f'do = "haptic_gain"\n{gains}')
    assert msg == "step 2: give either beta or times_limit (the gain as a multiple of the limit)"


def test_an_assert_outside_the_language_is_refused_when_the_file_is_read(tmp_path: Path) -> None:
    msg = refusal(tmp_path, "do = \"assert\"\nthat = \"__import__('os').system('true')\"\n")
    expected = "assert \"__import__('os').system('true')\": Call is not allowed in an assertion"
    assert msg == f"step 2.that: {expected}"


def test_every_error_of_a_file_is_named(tmp_path: Path) -> None:
    msg = refusal(tmp_path, 'do = "wait"\n\n[[step]]\ndo = "grip"\nclosure = 2\n')
    assert msg == "step 2.seconds: Field required; step 3.closure: Input should be less than or equal to 1"


@pytest.mark.parametrize(
    ("head", "expected"),
    [
        ('summary = "s"\n', "name: Field required"),
        (
            'name = "t"\nsummary = "s"\ninstrument = "scalpel"\n',
            "instrument: Input should be 'wrist-forceps'",
        ),
        ('name = "t"\nsummary = "s"\ncolour = 1\n', "colour: Extra inputs are not permitted"),
    ],
)
def test_session_fields_are_checked(tmp_path: Path, head: str, expected: str) -> None:
    assert refusal(tmp_path, '[[step]]\ndo = "enable"\n', head=head).startswith(expected)


def test_a_session_without_steps_is_refused(tmp_path: Path) -> None:
    msg = refusal(tmp_path, "step = []\n", head='name = "t"\nsummary = "s"\n')
    assert msg.startswith("step: List should have at least 1 item"), msg


def test_a_file_that_is_not_toml_or_not_there_is_refused(tmp_path: Path) -> None:
    assert refusal(tmp_path, "", head="name = \n").startswith("not TOML: ")
    with pytest.raises(ParameterError, match="no such session file"):
        S.load_session(tmp_path / "absent.toml")


# --------------------------------------------------------------------------------- expressions
NAMES = {"a": 1.0, "b": 2.0, "state": "ENABLED", "rcm_registered": True, "faults": 0}


def ev(text: str) -> object:
    return evaluate(compile_expr(text), NAMES)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("a < b", True),
        ("a >= b", False),
        ("a + b * 2 == 5", True),
        ("(a + b) / 2 == 1.5", True),
        ("b - a - 1 == 0", True),
        ("-a < 0", True),
        ("1 < a + 0.5 < 2", True),
        ("1 < a < 0.5", False),
        ("a != b", True),
        ("a > 3 or b > 1", True),
        ("a > 0 and b > 3", False),
        ("not a > 3", True),
        ("abs(a - b) == 1", True),
        ("min(a, b) == 1 and max(a, b, 3) == 3", True),
        ("state == 'ENABLED' and rcm_registered and faults == 0", True),
    ],
)
def test_the_language_accepts_comparisons_arithmetic_logic_and_abs_min_max(text: str, value: bool) -> None:
    assert ev(text) is value


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("a.real > 0", "Attribute"),
        ("a.__class__", "Attribute"),
        ("abs.__call__(a) > 0", "Call"),
        ("[a][0] > 0", "Subscript"),
        ("NAMES['a'] > 0", "Subscript"),
        ("(lambda: 1)() == 1", "Call"),
        ("lambda: 1", "Lambda"),
        ("open('/etc/passwd')", "Call"),
        ("__import__('os').system('true')", "Call"),
        ("eval('1') == 1", "Call"),
        ("sum([a, b]) > 0", "Call"),
        ("round(a) == 1", "Call"),
        ("a ** 2 > 0", "BinOp"),
        ("a % 2 == 1", "BinOp"),
        ("a if b else 0", "IfExp"),
        ("(x := 1) > 0", "NamedExpr"),
        ("f'{a}' == '1'", "JoinedStr"),
        ("[x for x in (a, b)]", "ListComp"),
        ("a is None", "Is"),
        ("a in (1, 2)", "In"),
        ("~a > 0", "Invert"),
        ("max(a, key=b) > 0", "keyword"),
    ],
)
def test_the_language_refuses_everything_else(text: str, what: str) -> None:
    with pytest.raises(ParameterError) as exc:
        compile_expr(text)
    assert str(exc.value) == f"assert {text!r}: {what} is not allowed in an assertion"


@pytest.mark.parametrize("text", ["import os", "a <", "a = 1", "def f(): pass"])
def test_statements_and_broken_text_are_not_expressions(text: str) -> None:
    with pytest.raises(ParameterError, match=r"^assert .*: not an expression \(invalid syntax"):
        compile_expr(text)


def test_a_function_must_be_called() -> None:
    with pytest.raises(ParameterError, match=r"abs is a function: call it, e\.g\. abs\(x\)"):
        compile_expr("abs")
    with pytest.raises(ParameterError, match="min is a function"):
        compile_expr("a < min")


def test_an_unknown_name_says_which_names_are_known() -> None:
    with pytest.raises(KeyError) as exc:
        ev("rcm_eror_mm < 3")
    assert exc.value.args[0] == "rcm_eror_mm is not known now (known: a, b, faults, rcm_registered, state)"


# ----------------------------------------------------------------------------------- readings
def operating_state(**over: object) -> P.OperatingState:
    fields: dict[str, object] = {
        "seq": 3,
        "stamp": 12.5,
        "state": P.State.ENABLED,
        "is_homed": True,
        "is_busy": False,
        "mode": P.Mode.PIVOT,
        "faults": ["valve_j2"],
        "last_event": "mode",
        "haptic_gain": 12.0,
        "haptic_gain_max": 16.4,
        "instrument": P.Instrument.WRIST_FORCEPS,
        "rcm_registered": True,
        "register_rcm_allowed": False,
        "register_rcm_reason": "already registered",
        "commanders": ["console"],
        "io": "sim",
    }
    return P.OperatingState(**(fields | over))


def view(**over: object) -> P.RobotStateView:
    fields: dict[str, object] = {
        "id": "arm1",
        "online": True,
        "age_s": 0.01,
        "operating_state": operating_state(),
        "arm_js": [0.0] * 6,
        "forceps_js": [0.0, 0.0, 0.3],
        "tool_position_m": [0.0, 0.8, -0.13],
        "rcm_m": [0.0, 0.72, -0.135],
        "pivot_measured": [math.radians(10.0), math.radians(-5.0), 0.08, 0.0],
        "pivot_setpoint": [math.radians(10.5), math.radians(-5.0), 0.08, 0.0],
        "rcm_error_m": 0.0012,
        "tip_force_n": [3.0, 0.0, 4.0],
        "grasp_force_n": 0.5,
        "grasp_torque_nm": 0.021,
        "displayed_torque_nm": 0.25,
        "true_tip_force_n": [3.0, 0.0, 2.0],
        "lease": P.LeaseInfo(holder="alice"),
        "console_target": None,
    }
    return P.RobotStateView(**(fields | over))


def test_readings_give_the_documented_names_in_their_units() -> None:
    r = readings(view())
    assert set(r) == {
        "state", "mode", "rcm_registered", "haptic_gain", "haptic_gain_max", "faults", "rcm_error_mm",
        "yaw_deg", "pitch_deg", "depth_mm", "force_n", "true_force_n", "force_error_n",
        "grasp_torque_mnm", "displayed_torque_mnm",
    }  # fmt: skip
    assert r["state"] == "ENABLED" and r["mode"] == "pivot" and r["rcm_registered"] is True
    assert r["haptic_gain"] == 12.0 and r["haptic_gain_max"] == 16.4
    assert r["faults"] == 1
    assert r["rcm_error_mm"] == pytest.approx(1.2)
    assert r["yaw_deg"] == pytest.approx(10.0)
    assert r["pitch_deg"] == pytest.approx(-5.0)
    assert r["depth_mm"] == pytest.approx(80.0)
    assert r["force_n"] == pytest.approx(5.0)  # |(3, 0, 4)|
    assert r["true_force_n"] == pytest.approx(math.hypot(3.0, 2.0))
    assert r["force_error_n"] == pytest.approx(2.0)  # |(0, 0, 2)|
    assert r["grasp_torque_mnm"] == pytest.approx(21.0)
    assert r["displayed_torque_mnm"] == pytest.approx(250.0)


def test_readings_leave_out_what_the_robot_has_not_said() -> None:
    bare = view(
        operating_state=None,
        age_s=None,
        pivot_measured=None,
        pivot_setpoint=None,
        rcm_error_m=None,
        tip_force_n=None,
        true_tip_force_n=None,
        grasp_torque_nm=None,
        displayed_torque_nm=None,
    )
    assert readings(bare) == {}
    no_truth = readings(view(true_tip_force_n=None))
    assert "force_n" in no_truth and "true_force_n" not in no_truth and "force_error_n" not in no_truth


def test_a_shipped_assertion_over_readings() -> None:
    """The force-sensing session's check, evaluated over a view: 5 N estimated against 3.6 N true
    is 2 N off, more than 0.2 N + 20 %: it does not hold; the same estimate against 5 N true does."""
    that = "true_force_n > 0.2 and force_error_n < 0.2 + 0.2 * true_force_n"
    tree = compile_expr(that)
    assert evaluate(tree, readings(view())) is False
    assert evaluate(tree, readings(view(true_tip_force_n=[3.0, 0.0, 4.0]))) is True
    assert evaluate(compile_expr("abs(yaw_deg - 10) < 0.01 and depth_mm > 79"), readings(view())) is True


# ------------------------------------------------------------------- the runner's assert, no robot
class StillRobot(Robot):
    """A robot that only shows one view and takes every command (no transport)."""

    robot_id = "arm1"

    def __init__(self, v: P.RobotStateView) -> None:
        self.v = v
        self.sent: list[str] = []

    def command(self, verb: str, body: dict[str, Any] | None = None) -> P.OperatingState | None:
        self.sent.append(verb)
        return None

    def servo_pivot(self, yaw_rad: float, pitch_rad: float, depth_m: float, roll_rad: float = 0.0) -> None:
        raise AssertionError("not used")

    def view(self) -> P.RobotStateView:
        return self.v

    def info(self) -> P.RobotInfo:
        raise AssertionError("not used")

    def take_control(self, takeover: bool = False) -> None:
        self.sent.append("take_control")

    def release_control(self) -> None:
        self.sent.append("release_control")

    def close(self) -> None:
        pass


def run_asserts(tmp_path: Path, *that: str, v: P.RobotStateView | None = None) -> list[str]:
    body = "\n".join(f'[[step]]\ndo = "assert"\nthat = "{t}"\nwithin_s = 0.2\n' for t in that)
    session = S.load_session(session_file(tmp_path, body, head='name = "t"\nsummary = "s"\n\n'))
    lines: list[str] = []
    Runner(StillRobot(v or view()), session, out=lines.append).run()
    return lines


def test_the_runner_shows_the_readings_of_a_passing_assert(tmp_path: Path) -> None:
    lines = run_asserts(tmp_path, "rcm_error_mm < 3 and depth_mm > 79")
    assert lines[0] == "[1/1] assert(that=rcm_error_mm < 3 and depth_mm > 79, within_s=0.2)"
    assert lines[1].startswith("      ok (") and "rcm_error_mm=1.2, depth_mm=80" in lines[1]


@pytest.mark.parametrize(
    ("that", "why"),
    [
        ("rcm_error_mm > 3", "rcm_error_mm > 3 does not hold (rcm_error_mm=1.2)"),
        ("rcm_eror_mm < 3", "rcm_eror_mm < 3 does not hold (rcm_eror_mm is not known now (known: "),
        # a reading that is 0 now, and a comparison of text with a number: the step fails, no traceback
        (
            "force_n / faults > 1",
            "force_n / faults > 1 does not hold (cannot evaluate it now: float division",
        ),
        ("state > 3", "state > 3 does not hold (cannot evaluate it now: '>' not supported"),
    ],
)
def test_a_failing_assert_fails_its_step_with_why(tmp_path: Path, that: str, why: str) -> None:
    v = view(operating_state=operating_state(faults=[]))
    with pytest.raises(SessionFailedError) as exc:
        run_asserts(tmp_path, "faults == 0", that, v=v)
    msg = str(exc.value)
    assert msg.startswith(f"step 2/2 (assert) failed: {why}"), msg
    assert msg.endswith("; the robot is left ENABLED in pivot"), msg  # (a still robot stays where it is)
    assert [r.ok for r in exc.value.results] == [True, False]


def test_the_robot_clock_follows_the_robots_stamps_and_never_goes_back() -> None:
    """A scripted sine runs on the robot's time: its last state's stamp plus that state's age."""
    clock = RobotClock()
    assert clock.now(view(age_s=0.02)) == pytest.approx(12.52)
    assert clock.now(view(age_s=0.5)) == pytest.approx(13.0)
    # a newer state whose stamp shows the robot's loop behind the wall clock: the clock waits
    assert clock.now(view(operating_state=operating_state(stamp=12.9), age_s=0.0)) == pytest.approx(13.0)
    assert clock.now(view(operating_state=operating_state(stamp=13.1), age_s=0.0)) == pytest.approx(13.1)
    with pytest.raises(StepFailedError, match="no state from the robot"):
        clock.now(view(operating_state=None, age_s=None))
