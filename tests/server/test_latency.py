"""Latency in view: ``made_ms`` checked against the console's clock; the robot's servo latency and the
scene's drawn age reach /api/stats and the panel as p50/p99, with a warning past 100 ms (synthetic
delays: the windows are fed by hand, the clocks given)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import pytest
from conftest import ROBOT, Stack
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.node.latency import LatencyWindow
from pneuma.server.latency import LatencyLine, latencies, made_ns_from_ms, observe_drawn

NOW_NS = 1_800_000_000_000_000_000
BASE = f"/api/robots/{ROBOT}"


def timing(servo: P.LatencyStats | None, stamp: float = 10.0, wall_ns: int | None = None) -> P.Timing:
    return P.Timing(
        seq=0,
        stamp=stamp,
        rate_hz=1000.0,
        period_s=1e-3,
        realtime_ratio=1.0,
        lateness_p50_s=0.0,
        lateness_p99_s=0.0,
        lateness_max_s=0.0,
        missed_deadlines=0,
        ticks=1,
        behind=False,
        wall_ns=wall_ns,
        servo_latency=servo,
    )


@dataclass
class FakeLink:
    """What the latency code reads of a RobotLink: its newest timing and its info."""

    timing: P.Timing | None = None
    info: Any = None

    def latest(self, suffix: str, model: type) -> Any:
        return self.timing if suffix == P.TIMING else None


def window_of(*latencies_s: float) -> LatencyWindow:
    w = LatencyWindow()
    now = time.monotonic()
    for x in latencies_s:
        w.add(now, x)
    return w


# ----------------------------------------------------------------------------------- made_ms
def test_made_ms_within_the_clock_window_is_kept_in_ns() -> None:
    assert made_ns_from_ms(None, NOW_NS) is None
    assert made_ns_from_ms(NOW_NS * 1e-6 - 20.0, NOW_NS) == pytest.approx(NOW_NS - 20_000_000, abs=1e3)
    assert made_ns_from_ms(NOW_NS * 1e-6 + 100.0, NOW_NS) is not None  # a little ahead: clock skew


@pytest.mark.parametrize(
    ("offset_ms", "words"),
    [
        (2_000.0, ["made_ms", "+2000 ms", "valid is from 5 s before to 0.5 s after"]),
        (-60_000.0, ["-60000 ms"]),
    ],
)
def test_made_ms_in_the_future_or_stale_is_refused_saying_what_is_valid(
    offset_ms: float, words: list[str]
) -> None:
    with pytest.raises(ValueError) as err:
        made_ns_from_ms(NOW_NS * 1e-6 + offset_ms, NOW_NS)
    for w in words:
        assert w in str(err.value)


def test_a_made_ms_that_is_not_a_positive_finite_number_is_a_validation_error() -> None:
    for bad in ('"soon"', "-1", "0", "1e400"):
        with pytest.raises(P.ProtocolError, match="made_ms"):
            P.decode_inbound(P.PivotRate, f'{{"dt_s": 0.02, "made_ms": {bad}}}'.encode())


def test_the_api_refuses_a_future_or_malformed_made_ms_with_422_and_takes_a_current_one(clean: Stack) -> None:
    s = clean
    assert s.call("POST", f"{BASE}/lease", {"takeover": False}, who="alice").status == 200
    target = {"yaw_rad": 0.0, "pitch_rad": 0.0, "depth_m": 0.08}
    r = s.call("PUT", f"{BASE}/pivot", {**target, "made_ms": time.time() * 1e3 + 60_000}, who="alice")
    assert r.status == 422, r.body
    assert "made_ms" in r.body["detail"] and "valid is from 5 s before to 0.5 s after" in r.body["detail"]
    rate = {"dt_s": 0.02, "yaw_rad_s": 0.1, "made_ms": "soon"}
    r = s.call("POST", f"{BASE}/pivot/rate", rate, who="alice")
    assert r.status == 422 and "made_ms" in str(r.body["detail"]), r.body
    r = s.call("PUT", f"{BASE}/pivot", {**target, "made_ms": time.time() * 1e3}, who="alice")
    assert r.status == 409 and "pivot mode" in r.body["detail"], "past the made_ms check: not pivoting"


# ------------------------------------------------------------------------------------ stats
def test_the_stats_carry_p50_p99_and_no_warning_under_100_ms() -> None:
    servo = window_of(*[0.004] * 90, *[0.030] * 10).stats(time.monotonic())
    applied, scene, warning = latencies(FakeLink(timing(servo)), window_of(0.010, 0.012, 0.014))  # type: ignore[arg-type]
    assert applied is not None and applied.p50_s == pytest.approx(0.004)
    assert applied.p99_s == pytest.approx(0.030) and applied.count == 100
    assert scene is not None and scene.p50_s == pytest.approx(0.012) and scene.count == 3
    assert warning == ""


def test_past_100_ms_the_stats_warn_naming_which_latency() -> None:
    servo = window_of(*[0.010] * 95, *[0.180] * 5).stats(time.monotonic())  # a 5 % tail at 180 ms
    applied, scene, warning = latencies(FakeLink(timing(servo)), window_of(0.020))  # type: ignore[arg-type]
    assert applied is not None and applied.p99_s == pytest.approx(0.180)
    assert scene is not None and scene.p99_s == pytest.approx(0.020)
    assert warning.startswith("input-to-applied p99 180 ms") and "past 100 ms" in warning
    assert "robot-to-scene" not in warning
    _, _, both = latencies(FakeLink(timing(servo)), window_of(0.250))  # type: ignore[arg-type]
    assert both == "input-to-applied p99 180 ms and robot-to-scene p99 250 ms: past 100 ms"


def test_samples_older_than_10_s_leave_the_window() -> None:
    w = LatencyWindow()
    w.add(100.0, 0.5)
    w.add(109.0, 0.01)
    assert w.stats(109.5).count == 2  # type: ignore[union-attr]
    s = w.stats(110.5)
    assert s is not None and s.count == 1 and s.max_s == pytest.approx(0.01)
    assert w.stats(130.0) is None


def test_the_drawn_age_maps_the_robot_stamp_to_wall_clock_by_its_timing() -> None:
    now_ns = time.time_ns()
    link = FakeLink(timing(None, stamp=50.0, wall_ns=now_ns))  # robot clock 50.0 s is now
    w = LatencyWindow()
    observe_drawn(link, timing(None, stamp=49.93), w)  # type: ignore[arg-type]  # drawn: 70 ms old
    s = w.stats(time.monotonic())
    assert s is not None and s.count == 1
    assert 0.070 <= s.p50_s < 0.090
    observe_drawn(FakeLink(timing(None)), timing(None, stamp=1.0), w)  # type: ignore[arg-type]  # no wall_ns
    assert w.stats(time.monotonic()).count == 1  # type: ignore[union-attr]


# ------------------------------------------------------------------------------------ panel
@dataclass
class FakeClient:
    """A viser client as far as the latency block uses it: one HTML element, notifications."""

    html: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def gui(self) -> FakeClient:
        return self

    def add_html(self, content: str, order: float | None = None) -> FakeClient:
        return self

    @property
    def content(self) -> str:
        return self.html[-1]

    @content.setter
    def content(self, value: str) -> None:
        self.html.append(value)

    def add_notification(self, title: str, body: str, **_: Any) -> None:
        self.notes.append(body)


def test_the_panel_line_changes_at_most_twice_a_second_and_notifies_once_per_excursion() -> None:
    client, now = FakeClient(), [0.0]
    link = FakeLink(timing(window_of(0.005).stats(time.monotonic())))
    line = LatencyLine(client, link, window_of(0.020), clock=lambda: now[0])  # type: ignore[arg-type]
    line.refresh()
    assert "p50 5.0 ms" in client.html[-1] and "p50 20.0 ms" in client.html[-1]
    sent = len(client.html)
    line.refresh()  # the same text: nothing sent
    link.timing = timing(window_of(0.300).stats(time.monotonic()))
    now[0] = 0.2
    line.refresh()  # changed, but within 0.5 s of the last update
    assert len(client.html) == sent and client.notes == []
    for t in (0.6, 1.2, 1.8):
        now[0] = t
        line.refresh()
    assert "past 100 ms" in client.html[-1] and "p99 300.0 ms" in client.html[-1]
    assert client.notes == ["input-to-applied p99 300 ms: past 100 ms"], "one notice per excursion"
    assert client.html[-1].count("<br>") == 2, "three lines high whatever it says"
