"""The console trusts nothing from Zenoh: a peer's malformed, oversized or too deep messages are
dropped and counted, never kept, and junk keys are never heard; a robot is listed only while its
liveliness token and a valid info are there, and its viewer goes with its token; the robot ids a
peer may announce are bounded.

The real console (``pneuma.server.service.build``, its HTTP app served by uvicorn on a loopback port)
on one real Zenoh session, connected over loopback to a peer session that plays the robots."""

from __future__ import annotations

import gc
import json
import socket
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import uvicorn
import zenoh
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.urdf import build_urdf
from pneuma.robot.node.publisher import ARM_NAMES, FORCEPS_NAMES
from pneuma.server.access.limits import ZenohLimits
from pneuma.server.access.tokens import TokenStore
from pneuma.server.app import create_app
from pneuma.server.bridge import RobotLink
from pneuma.server.home import tokens_path
from pneuma.server.scene import RobotScene
from pneuma.server.service import Service, build
from pneuma.server.viewer import Viewer

LIMITS = ZenohLimits(max_robots=20, info_attempts=3, info_retry_s=0.2)
"""Room for the 15 fake robots and a few more; a robot without info given up on within a second."""
WAIT_S = 30.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def peer_session(listen: str) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", f'["{listen}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def robot_info(robot_id: str) -> P.RobotInfo:
    lim = NOMINAL.pivot
    return P.RobotInfo(
        robot_id=robot_id,
        io="sim",
        instrument=P.Instrument.WRIST_FORCEPS,
        rate_hz=1000.0,
        publish_hz=100.0,
        arm_joint_names=ARM_NAMES,
        forceps_joint_names=FORCEPS_NAMES,
        pivot_limits=P.PivotLimits(
            yaw_rad=list(lim.yaw_range_rad),
            pitch_rad=list(lim.pitch_range_rad),
            depth_m=list(lim.depth_range_m),
            roll_rad=list(lim.roll_range_rad),
            cone_half_angle_rad=lim.cone_half_angle_rad,
        ),
        haptic_gain_max=1.0,
        default_rcm_m=[0.0, 0.5, -0.2],
        servo_timeout_s=0.05,
        urdf=build_urdf(NOMINAL),
    )


def operating_state(seq: int) -> P.OperatingState:
    return P.OperatingState(
        seq=seq,
        stamp=float(seq),
        state=P.State.DISABLED,
        is_homed=True,
        is_busy=False,
        mode=P.Mode.JOINT,
        faults=[],
        last_event="",
        haptic_gain=0.0,
        haptic_gain_max=1.0,
        instrument=P.Instrument.WRIST_FORCEPS,
        rcm_registered=False,
        register_rcm_allowed=True,
        register_rcm_reason="",
        commanders=[],
        io="sim",
    )


@dataclass
class FakeRobots:
    """Robots played by a peer session: a liveliness token each, and an info queryable that answers
    with ``answer(robot_id)`` (None: no queryable at all)."""

    session: zenoh.Session
    declared: dict[str, list[Any]] = field(default_factory=dict)

    def announce(self, robot_id: str, answer: Callable[[str], bytes] | None = None) -> None:
        decl: list[Any] = []
        if answer is not None:
            payload = answer(robot_id)
            decl.append(
                self.session.declare_queryable(
                    f"pneuma/{robot_id}/info", lambda q: q.reply(q.key_expr, payload)
                )
            )
        decl.append(self.session.liveliness().declare_token(f"pneuma/{robot_id}/alive"))
        self.declared[robot_id] = decl

    def withdraw(self, robot_id: str) -> None:
        for d in reversed(self.declared.pop(robot_id)):
            d.undeclare()

    def put(self, robot_id: str, suffix: str, payload: bytes | str) -> None:
        self.session.put(
            f"pneuma/{robot_id}/{suffix}", payload, congestion_control=zenoh.CongestionControl.BLOCK
        )


def valid_info(robot_id: str) -> bytes:
    return robot_info(robot_id).to_json().encode()


@dataclass
class Console:
    service: Service
    base: str
    robots: FakeRobots
    token: str

    def call(self, path: str) -> tuple[int, Any]:
        req = urllib.request.Request(self.base + path, headers={"Authorization": f"Bearer {self.token}"})
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                text = r.read()
                return r.status, json.loads(text) if "json" in r.headers.get("content-type", "") else text
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode("utf-8", "replace")

    def get(self, path: str) -> Any:
        status, body = self.call(path)
        assert status == 200, f"GET {path}: {status} {body}"
        return body

    def listed(self) -> set[str]:
        return {r["id"] for r in self.get("/api/robots")}

    def stats(self) -> dict[str, Any]:
        body: dict[str, Any] = self.get("/api/stats")
        return body


def console_threads() -> set[threading.Thread]:
    """Live threads but the HTTP server's pool (its workers idle on after a request)."""
    return {t for t in threading.enumerate() if not t.name.startswith("AnyIO worker")}


def robot_objects() -> list[str]:
    """The robots' links, viewers and scenes still in memory (after a collection)."""
    gc.collect()
    return [o.__class__.__name__ for o in gc.get_objects() if isinstance(o, Viewer | RobotLink | RobotScene)]


def until(pred: Callable[[], Any], what: str, timeout_s: float = WAIT_S) -> Any:
    deadline = time.monotonic() + timeout_s
    while True:
        out = pred()
        if out:
            return out
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not within {timeout_s} s")
        time.sleep(0.05)


def start_console(tmp_path: Path, limits: ZenohLimits) -> Iterator[Console]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    peer = peer_session(endpoint)
    service = build(connect=[endpoint], home=tmp_path, zenoh_limits=limits)
    token = TokenStore(tokens_path(tmp_path)).create("monitor", "carol")
    robots = FakeRobots(peer)
    port = free_port()
    config = uvicorn.Config(create_app(service.console, service.viewers), port=port, log_level="warning")
    http = uvicorn.Server(config)
    thread = threading.Thread(target=http.run, name="test-http", daemon=True)
    thread.start()
    try:
        until(lambda: http.started, "the HTTP server up")
        yield Console(service, f"http://127.0.0.1:{port}", robots, token)
    finally:
        http.should_exit = True
        thread.join(10)
        for rid in list(robots.declared):
            robots.withdraw(rid)
        service.close()
        peer.close()


@pytest.fixture
def console(tmp_path: Path) -> Iterator[Console]:
    yield from start_console(tmp_path, LIMITS)


def test_malformed_oversized_and_deep_messages_are_dropped_and_counted_and_junk_keys_never_heard(
    console: Console,
) -> None:
    c = console
    c.robots.announce("fuzz", valid_info)
    until(lambda: "fuzz" in c.listed(), "fuzz listed")
    c.robots.put("fuzz", P.OPERATING_STATE, operating_state(1).to_json())
    until(lambda: c.get("/api/robots/fuzz/state")["operating_state"], "the valid state")

    bad = {
        "invalid": [
            b'{"state": ',  # not JSON
            b'{"state": "BOGUS"}',  # JSON, not an OperatingState
            operating_state(2).to_json().replace('"haptic_gain":0.0', '"haptic_gain":NaN').encode(),
            b"[1, 2, 3]",
        ],
        "too_large": [b'{"pad": "' + b"x" * (P.MAX_PUBLISHED_BYTES + 1) + b'"}'],
        "too_deep": [b"[" * 50 + b"]" * 50, b'{"a":' * 20 + b"1" + b"}" * 20],
    }
    for payloads in bad.values():
        for payload in payloads:
            c.robots.put("fuzz", P.OPERATING_STATE, payload)
    n_junk = 2000
    for i in range(n_junk):
        c.robots.put("fuzz", f"junk/{i}", b"{}")
    c.robots.put("fuzz", P.ARM_MEASURED_JS, b'{"position": "not a list"}')
    # the console subscribes to the table's keys alone: the junk never reaches it; the arm's state
    # waits in Zenoh until a reader asks for it (the state view does), and is counted then
    expected = {"invalid": len(bad["invalid"]) + 1, "too_large": 1, "too_deep": 2, "unknown_key": 0}

    def counted() -> bool:
        c.get("/api/robots/fuzz/state")
        return bool(c.stats()["robots"]["fuzz"]["dropped"] == expected)

    until(counted, f"the drops counted as {expected} (last: {c.stats()['robots']['fuzz']})")
    stats = c.stats()["robots"]["fuzz"]
    assert stats["last_drop"].startswith("invalid: arm/measured_js"), stats["last_drop"]

    # the console stays correct: listed, its last valid state kept, never a 500
    summary = {r["id"]: r for r in c.get("/api/robots")}["fuzz"]
    assert summary["state"] == "DISABLED" and summary["mode"] == "joint", summary
    view = c.get("/api/robots/fuzz/state")
    assert view["operating_state"]["seq"] == 1 and view["arm_js"] is None, view
    link = c.service.console.bridge.links["fuzz"]
    assert link.latest("junk/0", P.Message) is None
    assert set(link._latest) <= set(P.PUBLISHED), sorted(link._latest)
    c.robots.put("fuzz", P.OPERATING_STATE, operating_state(3).to_json())
    until(lambda: c.get("/api/robots/fuzz/state")["operating_state"]["seq"] == 3, "the next valid state")


def test_fifteen_fake_robots_are_listed_while_announced_and_gone_with_their_viewers(
    console: Console,
) -> None:
    c = console
    threads_before = console_threads()
    ids = [f"fake{i:02d}" for i in range(15)]
    for rid in ids:
        c.robots.announce(rid, valid_info)
    until(lambda: c.listed() == set(ids), "all 15 listed", timeout_s=60.0)
    until(lambda: set(c.service.viewers) == set(ids), "a viewer for each", timeout_s=60.0)
    ports = [v.port for v in c.service.viewers.values()]
    assert c.call("/robots/fake00/monitor")[0] != 404, "the viewer's page is served while listed"
    stats = c.stats()
    assert set(stats["robots"]) == set(ids) and stats["zenoh"]["robots_listed"] == 15, stats["zenoh"]
    assert len(console_threads() - threads_before) >= 15, "a viewer's threads for each robot"

    for rid in ids:
        c.robots.withdraw(rid)
    until(lambda: not c.listed(), "all 15 gone from /api/robots")
    until(lambda: not c.service.viewers, "their viewers removed")
    assert c.stats() == {"robots": {}, "zenoh": c.stats()["zenoh"]}
    assert c.stats()["zenoh"]["robots_listed"] == 0 and c.stats()["zenoh"]["robots_pending"] == 0
    until(lambda: console_threads() <= threads_before, "the viewers' and links' threads ended")
    until(lambda: not robot_objects(), "no link, viewer or scene of theirs left in memory", 10.0)
    for port in ports:  # each viewer's viser server is closed
        with socket.socket() as s:
            assert s.connect_ex(("127.0.0.1", port)) != 0, f"viewer port {port} still open"
    status, body = c.call("/robots/fake00/monitor")
    assert status == 404, body

    # announced again: a new robot, listed again
    c.robots.announce("fake00", valid_info)
    until(lambda: c.listed() == {"fake00"}, "fake00 listed again")


def test_a_robot_without_a_valid_info_is_not_listed(console: Console) -> None:
    c = console
    c.robots.announce("silent")  # a token, no info queryable
    c.robots.announce("garbled", lambda rid: b'{"robot_id": "garbled"}')
    c.robots.announce("impostor", lambda rid: valid_info("someone_else"))
    c.robots.announce("real", valid_info)
    until(lambda: "real" in c.listed(), "the robot with info listed")
    until(lambda: c.stats()["zenoh"]["refused"]["no_info"] == 3, "the three without info refused")
    assert c.listed() == {"real"}
    assert set(c.service.viewers) == {"real"}
    zstats = c.stats()["zenoh"]
    assert zstats["robots_pending"] == 0 and zstats["robots_listed"] == 1, zstats
    status, body = c.call("/api/robots/silent/state")
    assert status == 404 and "silent" in body, body


def test_robot_ids_past_the_bound_are_refused_and_counted(tmp_path: Path) -> None:
    for c in start_console(tmp_path, ZenohLimits(max_robots=3, info_attempts=2, info_retry_s=0.2)):
        for i in range(5):
            c.robots.announce(f"many{i}", valid_info)
        c.robots.announce("not.an.id", valid_info)
        until(lambda: c.stats()["zenoh"]["refused"]["too_many_robots"] == 2, "two refused")  # noqa: B023
        until(lambda: len(c.listed()) == 3, "three listed")  # noqa: B023
        assert c.stats()["zenoh"]["refused"]["bad_id"] == 1
        assert c.stats()["zenoh"]["max_robots"] == 3
        # one goes: room for one more, announced again
        gone = sorted(c.listed())[0]
        c.robots.withdraw(gone)
        until(lambda: gone not in c.listed(), f"{gone} gone")  # noqa: B023
        c.robots.announce("late", valid_info)
        until(lambda: "late" in c.listed(), "the late robot listed")  # noqa: B023


def test_a_token_declared_again_at_once_is_one_robot_with_one_viewer(console: Console) -> None:
    c = console
    c.robots.announce("flappy", valid_info)
    until(lambda: "flappy" in c.service.viewers, "flappy's viewer")
    first = c.service.viewers["flappy"]
    for _ in range(5):  # a robot restarting, fast: gone and back before the console caught up
        c.robots.withdraw("flappy")
        c.robots.announce("flappy", valid_info)
    until(lambda: c.service.viewers.get("flappy") not in (None, first), "a new viewer for flappy")
    time.sleep(1.0)  # whatever was still under way has settled
    assert c.listed() == {"flappy"} and list(c.service.viewers) == ["flappy"]
    assert set(c.service.console.bridge.links) == {"flappy"} and not c.service.console.bridge.pending
    viewer = c.service.viewers["flappy"]
    assert viewer.link is c.service.console.bridge.links["flappy"], "the viewer shows the listed link"
    c.robots.put("flappy", P.OPERATING_STATE, operating_state(7).to_json())
    until(lambda: c.get("/api/robots/flappy/state")["operating_state"], "its state through the new link")
