"""The robot node takes commands and setpoints only from its commander, and reads nothing unbounded.

In process: a RobotNode on its own Zenoh session listening on a loopback port, the runtime ticked by
the test (lockstep: 1 ms of simulated time a tick), and peers on their own sessions connected to it:
one holding the commander credential, one not. The unauthorised peer's commands get error replies
naming the reason, its setpoints are dropped, an ``unauthorised`` event says so (rate-limited), and
the robot does not move; a replayed signed command is refused; the command log names the signed
sender. Oversized, deeply nested and malformed payloads are refused with the reason, a seq beyond
2^53 is invalid, and a second sender cannot take the stream from the one streaming."""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.robot.node import credential as C  # noqa: N812
from pneuma.robot.node.auth import Signer
from pneuma.robot.node.config import client_config, robot_config
from pneuma.robot.node.node import RobotNode
from pneuma.robot.runtime.loop import Pacer
from pneuma.robot.runtime.supervisor import Supervisor
from pneuma.sim.robot_io import SimIO

ROBOT = "arm1"
DT = 1e-3
WAIT_S = 10.0
"""How long a message may take to come back on a loaded shared host (nothing waits this when quick)."""


def k(*parts: str) -> str:
    return P.key(ROBOT, *parts)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Heard:
    """Every message a peer hears from the robot (decoded JSON), in order."""

    msgs: list[tuple[str, Any]] = field(default_factory=list)
    cond: threading.Condition = field(default_factory=threading.Condition)

    def __call__(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key == k(P.PIVOT_SERVO_JP):  # what peers send the robot (megabytes, some of them)
            return
        with self.cond:
            self.msgs.append((key, json.loads(sample.payload.to_bytes())))
            self.cond.notify_all()

    def on(self, suffix: str) -> list[Any]:
        with self.cond:
            return [d for key, d in self.msgs if key == k(suffix)]

    def wait(self, suffix: str, pred: Callable[[Any], bool], timeout: float = WAIT_S) -> Any:
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                for key, d in self.msgs:
                    if key == k(suffix) and pred(d):
                        return d
                left = deadline - time.monotonic()
                assert left > 0, f"nothing on {suffix} matched within {timeout} s"
                self.cond.wait(left)


class Rig:
    """The robot (node + runtime, ticked by hand) and two peers: the commander and a stranger."""

    def __init__(self, home: Path, params: RobotParams = NOMINAL) -> None:
        endpoint = self.endpoint = f"tcp/127.0.0.1:{_free_port()}"
        self.robot_session = zenoh.open(robot_config(listen=endpoint))
        self.io = SimIO(params)
        self.core = Supervisor(self.io, params)
        self.credential = C.issue(home / "commander.key", ROBOT)
        self.node = RobotNode(self.core, ROBOT, self.robot_session, Pacer(1.0 / DT), self.credential)
        self.commander = zenoh.open(client_config(endpoint))
        self.stranger = zenoh.open(client_config(endpoint))
        self.signer = Signer(self.credential, "console-test")
        self.heard = Heard()
        self._sub = self.stranger.declare_subscriber(k("**"), self.heard)  # reading needs no credential
        self.k = 0
        deadline = time.monotonic() + WAIT_S
        while not list(self.stranger.get(k(P.INFO), timeout=1.0)):
            assert time.monotonic() < deadline, "the robot's info never answered"
        self.tick(5)

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.core.tick(self.k * DT)
            self.k += 1

    def query(
        self, s: zenoh.Session, verb: str, payload: bytes = b"{}", attachment: bytes | None = None
    ) -> tuple[bool, dict[str, Any]]:
        replies = list(s.get(k(P.CMD, verb), payload=payload, attachment=attachment, timeout=WAIT_S))
        assert len(replies) == 1, f"{verb}: {len(replies)} replies"
        r = replies[0]
        sample = r.ok if r.ok is not None else r.err
        assert sample is not None
        return r.ok is not None, json.loads(sample.payload.to_bytes())

    def signed(self, verb: str, payload: bytes = b"{}", sender: str = "console:alice") -> tuple[bool, dict]:
        att = self.signer.attachment(k(P.CMD, verb), payload, sender=sender)
        return self.query(self.commander, verb, payload, att)

    def servo(self, s: zenoh.Session, payload: bytes, signer: Signer | None = None) -> None:
        att = None if signer is None else signer.attachment(k(P.PIVOT_SERVO_JP), payload)
        s.put(k(P.PIVOT_SERVO_JP), payload, attachment=att)

    def pivot_mode(self) -> list[float]:
        """Enabled, the RCM registered at the still tool tip, in pivot mode: the measured pivot."""
        assert self.signed("enable")[0]
        for _ in range(4000):
            if self.core.register_allowed().ok:
                break
            self.tick()
        good, reply = self.signed("register_rcm")
        assert good, reply
        good, reply = self.signed("mode", b'{"mode": "pivot"}')
        assert good, reply
        p = self.core.snapshot().pivot_measured
        assert p is not None
        return [float(x) for x in p]

    def close(self) -> None:
        self.node.close()
        for s in (self.stranger, self.commander, self.robot_session):
            with contextlib.suppress(zenoh.ZError):
                s.close()
        self.io.close()


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[Rig]:
    r = Rig(tmp_path)
    try:
        yield r
    finally:
        r.close()


SLOW_WATCHDOG = dataclasses.replace(NOMINAL, safety=dataclasses.replace(NOMINAL.safety, servo_timeout_s=1.0))
"""A 1 s servo timeout: the stream's holder keeps it across this shared host's stalls."""


def _servo(seq: Any, position: list[Any]) -> bytes:
    return json.dumps({"seq": seq, "position": position}).encode()


def test_a_stranger_cannot_command_and_the_robot_does_not_move(rig: Rig) -> None:
    """Enabled in hold by its commander, the robot refuses the stranger's disable, pause, home,
    mode, estop and enable (no authenticator, or a bare name as attachment): each an error reply
    'unauthorised (missing|malformed)' and an unauthorised event naming the key; it stays ENABLED in
    hold, its hold setpoint where it was, and nothing of it reaches the command log."""
    good, reply = rig.signed("enable")
    assert good and reply["state"]["state"] == "ENABLED"
    rig.tick(50)
    before = rig.core.snapshot()
    for verb, payload, attachment, failure in [
        ("disable", b"{}", None, "missing"),
        ("pause", b"{}", None, "missing"),
        ("home", b"{}", None, "missing"),
        ("mode", b'{"mode": "hand-guide"}', None, "missing"),
        ("estop", b"{}", b"console:alice", "malformed"),
        ("enable", b"{}", b"console:alice", "malformed"),
    ]:
        good, reply = rig.query(rig.stranger, verb, payload, attachment)
        assert not good and not reply["ok"], (verb, reply)
        assert reply["error"].startswith(f"unauthorised ({failure}): "), reply["error"]
        assert "credential" in reply["error"] or "authenticator" in reply["error"]
        ev = rig.heard.wait(
            P.EVENTS, lambda d, v=verb: d["kind"] == "unauthorised" and f"cmd/{v}:" in d["detail"]
        )
        assert failure in ev["detail"]
    rig.tick(200)
    after = rig.core.snapshot()
    assert after.state == P.State.ENABLED and after.mode == P.Mode.HOLD and after.faults == []
    assert np.allclose(after.q_setpoint, before.q_setpoint, atol=1e-4), "the hold setpoint moved"
    logged = rig.heard.on(P.COMMAND_LOG)
    assert [d["verb"] for d in logged] == ["enable"] and rig.node.unauthorised == 6


def test_a_replayed_command_is_refused_and_the_log_names_the_signed_sender(rig: Rig) -> None:
    """The commander's signed enable works, logged as the name it signed; the same query sent again
    (payload and attachment captured) is refused as replayed; a fresh signature works again."""
    payload = b"{}"
    att = rig.signer.attachment(k(P.CMD, "disable"), payload, sender="console:alice")
    good, reply = rig.signed("enable", sender="console:bob")
    assert good and reply["state"]["state"] == "ENABLED"
    good, reply = rig.query(rig.commander, "disable", payload, att)
    assert good and reply["state"]["state"] == "DISABLED"
    assert rig.signed("enable")[0]
    good, reply = rig.query(rig.stranger, "disable", payload, att)  # the captured disable, replayed
    assert not good and reply["error"].startswith("unauthorised (replayed): "), reply
    assert rig.core.snapshot().state == P.State.ENABLED
    ev = rig.heard.wait(P.EVENTS, lambda d: d["kind"] == "unauthorised")
    assert "cmd/disable: replayed" in ev["detail"]
    log = rig.heard.wait(P.COMMAND_LOG, lambda d: d["verb"] == "enable")
    assert log["who"] == "console:bob" and log["ok"]
    assert [d["who"] for d in rig.heard.on(P.COMMAND_LOG)][:2] == ["console:bob", "console:alice"]


def test_a_strangers_setpoints_are_dropped_and_the_arm_stays(rig: Rig) -> None:
    """In pivot mode, the stranger streams a target 50 mm deeper: each setpoint dropped with an
    unauthorised event, and the pivot setpoint does not move; the commander's signed setpoint
    (10 mm deeper) moves it. A flood of 300 unsigned setpoints gives at most the limiter's burst
    of events and a count of the rest (no flood of the event stream)."""
    rig.pivot_mode()
    sp0 = rig.core.snapshot().pivot_setpoint  # where the pivot servo holds before any stream
    assert sp0 is not None
    far = [sp0[0], sp0[1], sp0[2] + 0.05, sp0[3]]  # near the RCM only the insertion moves
    for seq in range(5):
        rig.servo(rig.stranger, _servo(seq, far))
    rig.heard.wait(P.EVENTS, lambda d: d["kind"] == "unauthorised" and "pivot/servo_jp" in d["detail"])
    deadline = time.monotonic() + WAIT_S
    while rig.node.unauthorised < 5:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    rig.tick(200)
    s = rig.core.snapshot()
    assert s.mode == P.Mode.PIVOT
    assert s.pivot_setpoint is not None and np.array_equal(s.pivot_setpoint, sp0), (s.pivot_setpoint, sp0)
    near = [sp0[0], sp0[1], sp0[2] + 0.01, sp0[3]]
    deadline = time.monotonic() + WAIT_S
    for seq in itertools.count():  # the commander's stream, a setpoint every 5 ms of the robot's time
        rig.servo(rig.commander, _servo(seq, near), rig.signer)
        time.sleep(0.002)  # for it to arrive before the ticks (as a 200 Hz stream would)
        rig.tick(5)
        sp = rig.core.snapshot().pivot_setpoint
        if sp is not None and float(sp[2]) - float(sp0[2]) > 1e-5:  # on its way (accelerating) to +10 mm
            break
        assert time.monotonic() < deadline, "the commander's setpoints never moved the pivot setpoint"
    n0 = len(rig.heard.on(P.EVENTS))
    for seq in range(300):
        rig.servo(rig.stranger, _servo(seq, far))
    deadline = time.monotonic() + WAIT_S
    while rig.node.unauthorised < 305:
        assert time.monotonic() < deadline, rig.node.unauthorised
        time.sleep(0.01)
    time.sleep(0.3)
    flood = [d for d in rig.heard.on(P.EVENTS)[n0:] if d["kind"] == "unauthorised"]
    assert 1 <= len(flood) <= rig.node.limiter.burst + 10, len(flood)


def test_oversized_nested_and_malformed_input_is_refused_with_the_reason(rig: Rig) -> None:
    """Signed commands: 5 MB, and 100 000 nested brackets, are refused before parsing (their size),
    3 kB of nesting for its depth; a servo setpoint with depth NaN, infinite or a string, a seq of
    1e40 or 10^40: dropped, each with a dropped event saying why. No RecursionError: every one is
    an answer."""
    huge = b'{"beta": ' + b"1" * 5_000_000 + b"}"
    good, reply = rig.signed("haptic_gain", huge)
    assert not good and f"{len(huge)} bytes, more than the 4096" in reply["error"], reply["error"][:200]
    deep = b'{"beta": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    good, reply = rig.signed("haptic_gain", deep)
    assert not good and "bytes, more than the 4096" in reply["error"]
    nested = b'{"beta": ' + b"[" * 1500 + b"]" * 1500 + b"}"
    good, reply = rig.signed("haptic_gain", nested)
    assert not good and reply["error"].startswith("haptic_gain payload: JSON nested 1501 deep"), reply
    p0 = rig.pivot_mode()
    cases = [
        (_servo(1, [p0[0], p0[1], "0.05", p0[3]]), "position.2"),
        (_servo(2, [p0[0], p0[1], 1e400, p0[3]]), "position.2: Infinity is not a finite number"),
        (_servo(3, [p0[0], p0[1], 1e400 * 0, p0[3]]), "position.2: NaN is not a finite number"),
        (b'{"seq": 1e40, "position": [0, 0, 0.05, 0]}', "seq"),
        (_servo(10**40, p0), "seq: Input should be less than or equal to 9007199254740991"),
        (b'{"seq": 5, "position": ' + b"[" * 2000 + b"]" * 2000 + b"}", "JSON nested"),
    ]
    for payload, words in cases:
        n = rig.node.dropped
        rig.servo(rig.commander, payload, rig.signer)
        ev = rig.heard.wait(
            P.EVENTS, lambda d, n=n: d["kind"] == "dropped" and f"so far: {n + 1})" in d["detail"]
        )
        assert "servo_jp from console-test" in ev["detail"] and words in ev["detail"], (words, ev["detail"])
    pub_n = rig.node.dropped
    rig.servo(rig.commander, b"x" * 5_000_000, rig.signer)
    ev = rig.heard.wait(P.EVENTS, lambda d: d["kind"] == "dropped" and f"so far: {pub_n + 1})" in d["detail"])
    assert "servo_jp: 5000000 bytes, more than the 4096" in ev["detail"]


def test_another_sender_cannot_take_the_stream_from_its_holder(tmp_path: Path) -> None:
    """The console streams (seq from 0); a script with the credential sends a setpoint with a far
    higher seq: dropped (the stream is the console's), and the console's next setpoint is taken.
    Once the console has been silent for the servo timeout (1 s here), the script may stream."""
    rig = Rig(tmp_path, SLOW_WATCHDOG)
    try:
        _holder_keeps_the_stream(rig)
    finally:
        rig.close()


def _holder_keeps_the_stream(rig: Rig) -> None:
    p0 = rig.pivot_mode()
    script = Signer(rig.credential, "script:lab")
    rig.servo(rig.commander, _servo(0, p0), rig.signer)
    rig.servo(rig.commander, _servo(1, p0), rig.signer)
    deadline = time.monotonic() + WAIT_S
    while rig.node.stream_holder != "console-test":
        assert time.monotonic() < deadline, "the console's stream never reached the node"
        time.sleep(0.005)
    rig.servo(rig.stranger, _servo(10**15, [p0[0] + 0.1, *p0[1:]]), script)
    ev = rig.heard.wait(P.EVENTS, lambda d: d["kind"] == "dropped" and "script:lab" in d["detail"])
    assert "the stream is console-test's" in ev["detail"]
    n = rig.node.dropped
    rig.servo(rig.commander, _servo(2, p0), rig.signer)
    time.sleep(0.2)
    assert rig.node.dropped == n, "the holder's next setpoint was dropped"
    time.sleep(SLOW_WATCHDOG.safety.servo_timeout_s + 0.05)
    assert rig.node.stream_holder is None  # silent for the timeout: nobody's
    rig.servo(rig.stranger, _servo(0, p0), script)
    deadline = time.monotonic() + WAIT_S
    while rig.node.stream_holder != "script:lab":
        assert time.monotonic() < deadline, "after the holder's silence the stream could not be taken"
        time.sleep(0.005)
    assert rig.node.dropped == n


class FakePacer:
    """The pacer as the node sees it: its rate and its stats, which the test sets."""

    rate_hz = 1000.0

    def __init__(self) -> None:
        self.behind = False

    def stats(self) -> Any:
        from types import SimpleNamespace

        ratio = 0.5 if self.behind else 1.0
        return SimpleNamespace(
            rate_hz=1000.0,
            period_s=1e-3 / ratio,
            realtime_ratio=ratio,
            lateness_p50_s=0.004 if self.behind else 2e-5,
            lateness_p99_s=0.030 if self.behind else 9e-5,
            lateness_max_s=0.045 if self.behind else 2e-4,
            missed_deadlines=120 if self.behind else 0,
            ticks=4000,
            behind=self.behind,
        )


def test_timing_is_published_and_in_info_and_falling_behind_is_an_event(rig: Rig) -> None:
    """timing carries the contract's fields; info carries them too; the pacer falling behind gives
    one loop_behind event, its recovery one loop_recovered."""
    pacer = FakePacer()
    rig.node.pacer = pacer  # type: ignore[assignment]
    rig.node.publish(0)
    t = rig.heard.wait(P.TIMING, lambda d: True)
    assert set(P.LoopTiming.model_fields) <= set(t) and t["realtime_ratio"] == 1.0 and not t["behind"]
    replies = list(rig.stranger.get(k(P.INFO), timeout=WAIT_S))
    info = P.decode(P.RobotInfo, replies[0].ok.payload.to_bytes())
    assert info.timing is not None and info.timing.rate_hz == 1000.0
    assert info.command_auth == P.AUTH_SCHEME
    pacer.behind = True
    for n in range(0, 3 * rig.node.timing_every, rig.node.timing_every):
        rig.node.publish(n)
    ev = rig.heard.wait(P.EVENTS, lambda d: d["kind"] == "loop_behind")
    assert "real-time ratio 0.50" in ev["detail"] and "p99 30.0 ms" in ev["detail"]
    pacer.behind = False
    rig.node.publish(0)
    rig.heard.wait(P.EVENTS, lambda d: d["kind"] == "loop_recovered")
    kinds = [d["kind"] for d in rig.heard.on(P.EVENTS)]
    assert kinds.count("loop_behind") == 1 and kinds.count("loop_recovered") == 1


BIG_SENDER = """
import sys, time, zenoh
from pneuma.robot.node.auth import Signer
from pneuma.robot.node.config import client_config
from pneuma.robot.node.credential import load
endpoint, path, key = sys.argv[1:4]
signer = Signer(load(path), "console-test")
s = zenoh.open(client_config(endpoint))
time.sleep(0.5)
big = b'{"seq": 1, "position": [' + b"0.0, " * 1_000_000 + b"0.0]}"
print(len(big), flush=True)
for line in sys.stdin:  # one 5 MB put per line the test writes
    s.put(key, big, attachment=signer.attachment(key, big), congestion_control=zenoh.CongestionControl.BLOCK)
    print("sent", flush=True)
s.close()
"""


def test_a_5_mb_setpoint_does_not_stall_the_loop(rig: Rig) -> None:
    """A paced 1 kHz loop (a tick that only notes the time) beside the node: three 5 MB servo_jp
    messages (a million-element position, signed) from another process are dropped unread, with
    events, and no gap between the loop's ticks around them is longer than 200 ms (parsed, one
    stalled the loop 0.3-0.9 s; this shared host's own stalls reach tens of ms)."""
    assert rig.credential.path is not None
    sender = subprocess.Popen(
        [sys.executable, "-c", BIG_SENDER, rig.endpoint, str(rig.credential.path), k(P.PIVOT_SERVO_JP)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert sender.stdin is not None and sender.stdout is not None
    size = int(sender.stdout.readline())
    times: list[float] = []
    pacer = Pacer(1000.0)
    stop = threading.Event()
    loop = threading.Thread(target=pacer.run, args=(lambda _t: times.append(time.monotonic()), stop))
    loop.start()
    try:
        time.sleep(0.3)
        dropped0 = rig.node.dropped
        t0 = time.monotonic()
        for _ in range(3):
            before = rig.node.dropped
            sender.stdin.write("go\n")
            sender.stdin.flush()
            assert sender.stdout.readline().strip() == "sent"
            deadline = time.monotonic() + WAIT_S
            while rig.node.dropped == before:
                assert time.monotonic() < deadline, "the 5 MB setpoint never reached the node"
                time.sleep(0.005)
        t1 = time.monotonic()
        time.sleep(0.1)
    finally:
        stop.set()
        loop.join(timeout=2.0)
        sender.stdin.close()
        sender.wait(timeout=10)
    assert rig.node.dropped - dropped0 == 3
    ticks = [t for t in times if t0 - 0.05 <= t <= t1 + 0.1]
    worst = max(b - a for a, b in itertools.pairwise(ticks))
    quiet = [t for t in times if t0 - 0.05 - (t1 - t0 + 0.15) <= t < t0 - 0.05]  # as long, before
    base = max((b - a for a, b in itertools.pairwise(quiet)), default=0.0)
    print(
        f"5 MB servo_jp x3: longest gap between ticks {worst * 1e3:.1f} ms over {t1 - t0:.3f} s "
        f"({base * 1e3:.1f} ms in as long before them)"
    )
    assert worst < 0.2, f"the loop stalled {worst * 1e3:.0f} ms"
    rig.heard.wait(P.EVENTS, lambda d: f"servo_jp: {size} bytes, more than the 4096" in d["detail"])


MODELS: dict[str, type[P.Published]] = {
    P.OPERATING_STATE: P.OperatingState,
    P.ARM_MEASURED_JS: P.JointState,
    P.ARM_SETPOINT_JS: P.JointState,
    P.TOOL_MEASURED_CP: P.CartesianPose,
    P.RCM_MEASURED_CP: P.RcmState,
    P.FORCEPS_MEASURED_JS: P.JointState,
    P.FORCEPS_MEASURED_CF: P.ForcepsWrench,
    P.GRASP_MEASURED_CF: P.GraspTorque,
    P.PRESSURES: P.Pressures,
    P.SIM_TRUTH: P.SimTruth,
    P.TIMING: P.Timing,
    P.EVENTS: P.Event,
}


def test_what_is_published_fits_its_schema_and_nothing_is_built_for_nobody(rig: Rig) -> None:
    """With a subscriber on every key, one state period of publications gives every key, each
    message valid as its schema's (strict); with nobody subscribed, the streams are not built (their
    seq stays) while the operating state still goes out at its rate."""
    for n in range(rig.node.state_every):
        rig.node.publish(n)
    for suffix, model in MODELS.items():
        if suffix == P.EVENTS:
            continue
        msgs = rig.heard.wait(suffix, lambda d: True) and rig.heard.on(suffix)
        for d in msgs:
            P.decode(model, json.dumps(d))
    rig._sub.undeclare()
    deadline = time.monotonic() + WAIT_S
    while rig.node.out.listened(P.ARM_MEASURED_JS):
        assert time.monotonic() < deadline, "the robot never saw its subscriber go"
        time.sleep(0.01)
    arm, state = rig.node.out.next_seq(P.ARM_MEASURED_JS), rig.node.out.next_seq(P.OPERATING_STATE)
    for n in range(3 * rig.node.state_every):
        rig.node.publish(n)
    assert rig.node.out.next_seq(P.ARM_MEASURED_JS) == arm
    assert rig.node.out.next_seq(P.OPERATING_STATE) == state + 3


def test_vent_is_a_command_of_its_own_refused_unless_withdrawn_or_confirmed(rig: Rig) -> None:
    """cmd/vent: refused without an RCM (the robot cannot tell the tool is out) with the reason;
    with confirm it vents (DISABLED); a stranger's confirmed vent is unauthorised."""
    assert rig.signed("enable")[0]
    good, reply = rig.query(rig.stranger, "vent", b'{"confirm": true}')
    assert not good and reply["error"].startswith("unauthorised (missing)")
    good, reply = rig.signed("vent")
    assert not good and reply["error"].startswith("vent refused: ") and "confirm" in reply["error"]
    assert reply["state"]["state"] == "ENABLED"
    good, reply = rig.signed("vent", b'{"confirm": true}')
    assert good and reply["state"]["state"] == "DISABLED", reply
    assert rig.core.snapshot().vented
