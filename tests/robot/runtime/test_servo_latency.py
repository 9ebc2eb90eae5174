"""The robot times each new pivot target that says when it was made (``made_ns``) to when it took it
for its next tick, and publishes the window on ``timing``. A real Zenoh session (no listening
endpoint) holds the node and a commander's link; the supervisor is ticked in lockstep."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh
from _supervisor_rig import Rig
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.client.link import RobotLink
from pneuma.robot.node.credential import issue
from pneuma.robot.node.node import RobotNode
from pneuma.robot.runtime.loop import Pacer

ROBOT = "arm1"


@pytest.fixture
def pivoting(tmp_path: Path) -> Iterator[tuple[Rig, RobotNode, RobotLink, list[float]]]:
    rig = Rig()
    pose = [float(x) for x in rig.pivot()]
    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    session = zenoh.open(conf)
    credential = issue(tmp_path / "commander.key", ROBOT)
    node = RobotNode(rig.sup, ROBOT, session, Pacer(1000.0), credential)  # not started: told when
    link = RobotLink(session, ROBOT, "test", credential)
    try:
        node.publish(0)
        _wait(lambda: link.state() is not None and link.state().mode == P.Mode.PIVOT)
        yield rig, node, link, pose
    finally:
        session.close()
        rig.io.close()


def _wait(pred: Callable[[], bool], timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


def _count(node: RobotNode) -> int:
    s = node.servo_latency.stats(time.monotonic())
    return 0 if s is None else s.count


def test_each_new_target_is_timed_once_from_made_to_taken_and_published(pivoting) -> None:
    rig, node, link, pose = pivoting
    link.set_target(pose)  # no made_ns: streamed, not timed
    link.stream_once()
    rig.tick()
    made_late = time.time_ns() - 150_000_000  # made 150 ms ago: a slow path
    link.set_target([pose[0] + 0.001, *pose[1:]], made_late)
    for _ in range(5):  # streamed again at the stream rate: its made_ns is timed on arrival only
        link.stream_once()
        rig.tick()
    _wait(lambda: _count(node) == 1)
    link.set_target([pose[0] + 0.002, *pose[1:]], time.time_ns())
    link.stream_once()
    rig.tick()
    _wait(lambda: _count(node) == 2)
    s = node.servo_latency.stats(time.monotonic())
    assert s is not None and s.count == 2
    assert 0.150 <= s.max_s < 1.0, s
    assert s.p50_s < s.p99_s <= s.max_s
    assert rig.snap().pivot_setpoint is not None

    node._publish_timing()
    _wait(lambda: (t := link.latest(P.TIMING, P.Timing)) is not None and t.servo_latency is not None)
    timing = link.latest(P.TIMING, P.Timing)
    assert timing is not None and timing.servo_latency is not None
    assert timing.servo_latency.count == 2 and timing.servo_latency.max_s >= 0.150
    assert timing.wall_ns is not None and abs(timing.wall_ns - time.time_ns()) < 2_000_000_000


@pytest.mark.parametrize("made", ["-5", "1.5e18", '"now"'])
def test_a_made_ns_that_is_not_a_count_of_ns_is_refused_with_the_field_named(made: str) -> None:
    payload = f'{{"seq": 1, "position": [0, 0, 0.1, 0], "made_ns": {made}}}'.encode()
    with pytest.raises(P.ProtocolError, match="made_ns"):
        P.decode_inbound(P.ServoPivot, payload)
