"""Through a router with mutual TLS and access control (``pneuma router --certs``), real Zenoh sessions.

In process: a router-mode session with the ACL ``robot/node/acl.py`` builds for a ``pneuma certs``
directory, listening on a free loopback port; the robot (RobotNode on the simulated runtime) and
every peer join it as Zenoh clients with their role's certificate. What is shown: a robot and a
console through the router (commands work, state arrives); a peer without a certificate of the CA
cannot connect; a monitor's certificate cannot command, even with the robot's commander credential
(the router drops the query and the setpoints, the robot never sees them) but can subscribe and read
``info``; one robot's certificate cannot publish, answer commands or announce itself as another robot;
a console's certificate announces its commander but cannot publish, answer or announce as a robot.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.node import acl, certs
from pneuma.robot.node import credential as C  # noqa: N812
from pneuma.robot.node.auth import Signer
from pneuma.robot.node.config import client_config, robot_config, router_config
from pneuma.robot.node.node import RobotNode
from pneuma.robot.runtime.loop import Pacer
from pneuma.robot.runtime.supervisor import Supervisor
from pneuma.sim.robot_io import SimIO

ROBOT = "arm1"
WAIT_S = 10.0
"""How long a message may take on a loaded shared host (nothing waits this when it arrives)."""
DENIED_S = 1.5
"""How long a denied message is waited for before it is taken as never arriving: many times the
loopback round trip through the router (about 1 ms here)."""
ROLES = ["router", "console", "monitor", "robot-arm1", "robot-arm2", "script-lab"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def cert_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("certs")
    certs.make(d, ROLES)
    return d


class Heard:
    """The keys (and payloads) a subscriber heard, waited on."""

    def __init__(self) -> None:
        self.msgs: list[tuple[str, bytes]] = []
        self.cond = threading.Condition()

    def __call__(self, sample: zenoh.Sample) -> None:
        with self.cond:
            self.msgs.append((str(sample.key_expr), sample.payload.to_bytes()))
            self.cond.notify_all()

    def heard_keys(self) -> list[str]:
        with self.cond:
            return [k for k, _ in self.msgs]

    def wait(self, key: str, timeout: float = WAIT_S) -> bytes | None:
        deadline = time.monotonic() + timeout
        with self.cond:
            while True:
                for k, payload in self.msgs:
                    if k == key:
                        return payload
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.cond.wait(left)


class Site:
    """A router with the project's ACL, the robot arm1 behind it, and sessions opened per role."""

    def __init__(self, cert_dir: Path, home: Path) -> None:
        self.dir = cert_dir
        self.endpoint = f"tcp/127.0.0.1:{_free_port()}"
        rules = acl.for_roles(r for r in certs.roles_in(cert_dir) if r != "router")
        self.router = zenoh.open(router_config([self.endpoint], certs.role_files(cert_dir, "router"), rules))
        self.sessions: list[zenoh.Session] = [self.router]
        self.robot_session = self.join("robot-arm1", robot=True)
        self.core = Supervisor(SimIO(NOMINAL), NOMINAL)
        self.credential = C.issue(home / "commander.key", ROBOT)
        self.node = RobotNode(
            self.core, ROBOT, self.robot_session, Pacer(1000.0), self.credential, publish_hz=50
        )
        self.node.start()
        self.k = 0
        self.tick(5)

    def join(self, role: str, robot: bool = False) -> zenoh.Session:
        files = certs.role_files(self.dir, role)
        make = robot_config if robot else client_config
        s = zenoh.open(make(router=self.endpoint, tls=files))
        self.sessions.append(s)
        return s

    def tick(self, n: int) -> None:
        for _ in range(n):
            self.core.tick(self.k * 1e-3)
            self.k += 1

    def command(self, s: zenoh.Session, verb: str, timeout: float = WAIT_S) -> list[dict[str, Any]]:
        """The replies to a signed ``verb`` (signed with the robot's own commander credential)."""
        key = P.key(ROBOT, P.CMD, verb)
        att = Signer(self.credential, "test").attachment(key, b"{}", sender="console:test")
        out = []
        for r in s.get(key, payload=b"{}", attachment=att, timeout=timeout):
            sample = r.ok if r.ok is not None else r.err
            assert sample is not None
            out.append(json.loads(sample.payload.to_bytes()))
        return out

    def close(self) -> None:
        self.node.close()
        for s in reversed(self.sessions):
            s.close()


@pytest.fixture
def site(cert_dir: Path, tmp_path: Path) -> Iterator[Site]:
    s = Site(cert_dir, tmp_path)
    try:
        yield s
    finally:
        s.close()


def test_a_robot_and_a_console_through_the_router_command_and_see_state(site: Site) -> None:
    console = site.join("console")
    heard = Heard()
    console.declare_subscriber(P.key(ROBOT, "**"), heard)
    assert heard.wait(P.key(ROBOT, P.OPERATING_STATE)) is not None, "no state through the router"
    alive = [str(r.ok.key_expr) for r in console.liveliness().get(P.ALIVE_WILDCARD, timeout=WAIT_S) if r.ok]
    assert alive == [P.key(ROBOT, P.ALIVE)]
    replies = site.command(console, "enable")
    assert len(replies) == 1 and replies[0]["ok"], replies
    assert site.core.snapshot().state == P.State.ENABLED
    assert heard.wait(P.key(ROBOT, P.COMMAND_LOG)) is not None


def test_a_peer_without_a_certificate_of_the_ca_cannot_connect(site: Site, tmp_path: Path) -> None:
    tls_ep = site.endpoint.replace("tcp/", "tls/")
    plain = zenoh.Config()  # no TLS at all, on the tls/ port's address
    for key, value in (("mode", '"client"'), ("connect/endpoints", json.dumps([site.endpoint]))):
        plain.insert_json5(key, value)
    ca_only = zenoh.Config()  # trusts the router, shows no certificate
    for key, value in (
        ("mode", '"client"'),
        ("connect/endpoints", json.dumps([tls_ep])),
        ("transport/link/tls/root_ca_certificate", json.dumps(str(site.dir / "ca.pem"))),
    ):
        ca_only.insert_json5(key, value)
    other = tmp_path / "other"  # a certificate named console, signed by another CA
    certs.make(other, ["console"])
    theirs = certs.role_files(other, "console")
    forged = certs.RoleFiles("console", site.dir / "ca.pem", theirs.cert, theirs.key)
    for name, conf in (
        ("plain tcp", plain),
        ("no certificate", ca_only),
        ("another CA", client_config(router=site.endpoint, tls=forged)),
    ):
        with pytest.raises(zenoh.ZError):
            zenoh.open(conf).close()
            pytest.fail(f"{name}: connected to the TLS router")
    assert site.core.snapshot().state == P.State.DISABLED


def test_a_monitor_cannot_command_but_can_subscribe_and_read_info(site: Site) -> None:
    monitor = site.join("monitor")
    heard = Heard()
    monitor.declare_subscriber(P.key(ROBOT, "**"), heard)
    assert heard.wait(P.key(ROBOT, P.OPERATING_STATE)) is not None, "a monitor hears the state"
    infos = [r.ok for r in monitor.get(P.key(ROBOT, P.INFO), timeout=WAIT_S) if r.ok is not None]
    assert len(infos) == 1 and json.loads(infos[0].payload.to_bytes())["robot_id"] == ROBOT
    # signed with the robot's own commander credential: only the router stands in the way
    assert site.command(monitor, "enable", timeout=DENIED_S) == []
    servo = json.dumps({"seq": 1, "position": [0.0, 0.0, 0.05, 0.0]}).encode()
    monitor.put(P.key(ROBOT, P.PIVOT_SERVO_JP), servo)
    token = monitor.liveliness().declare_token(P.key(ROBOT, P.COMMANDERS, "intruder"))
    time.sleep(DENIED_S)
    site.tick(20)
    assert site.core.snapshot().state == P.State.DISABLED
    assert site.node.unauthorised == 0 and site.node.dropped == 0, "the robot saw the monitor's messages"
    time.sleep(0.1)  # a state published after the tick
    last = [json.loads(p) for k, p in heard.msgs if k == P.key(ROBOT, P.OPERATING_STATE)][-1]
    assert last["commanders"] == [], "the monitor's commander token reached the robot"
    assert P.key(ROBOT, P.COMMAND_LOG) not in heard.heard_keys()
    token.undeclare()
    # the same command from a console certificate reaches it (the ACL, not the credential, refused)
    console = site.join("console")
    replies = site.command(console, "enable")
    assert len(replies) == 1 and replies[0]["ok"], replies


def test_one_robots_certificate_cannot_publish_or_answer_as_another(site: Site) -> None:
    console = site.join("console")
    heard = Heard()
    console.declare_subscriber(f"{P.PREFIX}/**", heard)
    arm2 = site.join("robot-arm2", robot=True)
    fake_state = b'{"spoofed": true}'
    arm2.put(P.key(ROBOT, P.EVENTS), fake_state)
    arm2.put(P.key("arm2", P.EVENTS), b'{"own": true}')
    fake_alive = arm2.liveliness().declare_token(P.key("arm3", P.ALIVE))
    answered: list[str] = []
    fake_cmd = arm2.declare_queryable(
        P.key(ROBOT, P.CMD, "*"), lambda q: (answered.append(str(q.key_expr)), q.reply(q.key_expr, b"{}"))
    )
    assert heard.wait(P.key("arm2", P.EVENTS)) == b'{"own": true}', "a robot publishes its own keys"
    time.sleep(DENIED_S)
    assert fake_state not in [p for k, p in heard.msgs if k == P.key(ROBOT, P.EVENTS)]
    alive = {str(r.ok.key_expr) for r in console.liveliness().get(P.ALIVE_WILDCARD, timeout=DENIED_S) if r.ok}
    assert alive == {P.key(ROBOT, P.ALIVE)}, alive
    replies = site.command(console, "enable")
    assert len(replies) == 1 and replies[0]["ok"] and answered == [], (replies, answered)
    fake_cmd.undeclare()
    fake_alive.undeclare()


def test_a_console_certificate_commands_but_cannot_publish_as_a_robot(site: Site) -> None:
    watcher = site.join("monitor")
    heard = Heard()
    watcher.declare_subscriber(f"{P.PREFIX}/**", heard)
    console = site.join("console")
    console.put(P.key(ROBOT, P.EVENTS), b'{"spoofed": true}')
    fake_alive = console.liveliness().declare_token(P.key("arm9", P.ALIVE))
    fake_info = console.declare_queryable(P.key("arm9", P.INFO), lambda q: q.reply(q.key_expr, b"{}"))
    token = console.liveliness().declare_token(P.key(ROBOT, P.COMMANDERS, "lab"))
    time.sleep(DENIED_S)
    assert b'{"spoofed": true}' not in [p for k, p in heard.msgs if k == P.key(ROBOT, P.EVENTS)]
    alive = {str(r.ok.key_expr) for r in watcher.liveliness().get(P.ALIVE_WILDCARD, timeout=DENIED_S) if r.ok}
    assert alive == {P.key(ROBOT, P.ALIVE)}, alive
    assert list(watcher.get(P.key("arm9", P.INFO), timeout=DENIED_S)) == []
    deadline = time.monotonic() + WAIT_S  # its commander token does reach the robot
    while "lab" not in site.core.commanders:
        assert time.monotonic() < deadline, "the console's commander token never reached the robot"
        time.sleep(0.05)
    token.undeclare()
    fake_info.undeclare()
    fake_alive.undeclare()
