"""The child processes ``pneuma up``, ``pneuma demo`` and ``pneuma replay --console`` start and wait
for: a ``pneuma robot`` and a ``pneuma server``, ready, with fresh tokens (:func:`start_console`,
:func:`start_sim_stack`). Shared by the subcommands, beside :mod:`pneuma.robot.cli.common`."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

from pneuma.robot.cli.common import (
    CONSOLE_SERVO_TIMEOUT_MS,
    ENDPOINT_TEXT,
    READY_TIMEOUT_S,
    check_id,
    check_port,
    check_stop,
    endpoint_host_port,
    say,
)
from pneuma.robot.errors import ParameterError

PNEUMA = [sys.executable, "-m", "pneuma.robot.cli.main"]
"""The ``pneuma`` command, with the interpreter running this one."""


class Child:
    """A ``pneuma`` child process whose output is echoed to stderr with a prefix and kept for error
    reports; it is ready once it prints ``: ready``."""

    def __init__(self, name: str, argv: list[str]) -> None:
        self.name = name
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True
        )
        self.lines: deque[str] = deque(maxlen=40)
        self.ready = threading.Event()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if ": ready" in line:
                self.ready.set()
            say(f"[{self.name}] {line}", sys.stderr)

    def wait_ready(self, deadline: float) -> None:
        while not self.ready.wait(0.05):
            check_stop()
            if self.proc.poll() is not None:
                tail = "\n  ".join(list(self.lines)[-8:])
                raise ParameterError(f"the {self.name} process exited ({self.proc.returncode}):\n  {tail}")
            if time.monotonic() > deadline:
                raise ParameterError(f"the {self.name} process was not ready within {READY_TIMEOUT_S:g} s")

    def stop(self, timeout_s: float = 5.0) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@dataclass
class Stack:
    """A running console (and the robot started with it, if any), from :func:`start_console`."""

    children: list[Child]
    base: str
    robot_id: str
    operator_token: str
    monitor_token: str
    zenoh_endpoint: str

    @property
    def operator_url(self) -> str:
        return f"{self.base}/robots/{self.robot_id}/operator?token={self.operator_token}"

    @property
    def monitor_url(self) -> str:
        return f"{self.base}/robots/{self.robot_id}/monitor?token={self.monitor_token}"

    def print_urls(self) -> None:
        """The operator and monitor URLs on stdout, one a line, as scripts read them."""
        say(f"operator: {self.operator_url}")
        say(f"monitor: {self.monitor_url}")

    def check(self) -> None:
        for c in self.children:
            if c.proc.poll() is not None:
                raise ParameterError(f"the {c.name} process exited ({c.proc.returncode}); stopping")

    def stop(self) -> None:
        for c in reversed(self.children):  # the console first, so the robot sees its commander go
            c.stop()


def _wait_console(
    base: str, token: str, robot_id: str, deadline: float, children: list[Child], tls: Any = None
) -> None:
    """Until the console lists ``robot_id`` online and serves its monitor page (over HTTPS with
    ``tls``, the console's :class:`~pneuma.server.tls.TlsFiles`)."""
    import json
    import urllib.error
    import urllib.request

    ctx = None
    if tls is not None:
        from pneuma.server.tls import client_context

        ctx = client_context(tls)

    auth = {"Authorization": f"Bearer {token}"}
    req = urllib.request.Request(f"{base}/api/robots", headers=auth)
    last = "no answer from the console"
    while time.monotonic() < deadline:
        check_stop()
        for c in children:
            if c.proc.poll() is not None:
                raise ParameterError(f"the {c.name} process exited ({c.proc.returncode})")
        try:
            with urllib.request.urlopen(req, timeout=2, context=ctx) as r:
                robots = {x["id"]: x for x in json.loads(r.read())}
            seen = robots.get(robot_id)
            last = f"GET /api/robots: {robot_id} {'not listed' if seen is None else seen}"
            if seen is not None and seen.get("online"):
                page = urllib.request.Request(f"{base}/robots/{robot_id}/monitor", headers=auth)
                with urllib.request.urlopen(page, timeout=5, context=ctx) as r2:
                    if r2.status == 200:
                        return
                    last = f"GET /robots/{robot_id}/monitor: {r2.status}"
        except (urllib.error.URLError, OSError, ValueError) as exc:
            last = f"{type(exc).__name__}: {exc}"
        time.sleep(0.1)
    raise ParameterError(
        f"the console did not bridge robot {robot_id} within {READY_TIMEOUT_S:g} s (last: {last})"
    )


def start_console(
    endpoint: str,
    port: int,
    robot_id: str,
    host: str = "127.0.0.1",
    robot: list[str] | None = None,
    tls: Any = None,
    network: list[str] | None = None,
) -> Stack:
    """Start ``pneuma server`` connected to ``endpoint`` (after ``pneuma ROBOT...`` if ``robot`` is
    given) and wait until the console shows ``robot_id``; fresh ``up-operator`` and ``up-monitor``
    tokens. ``network``: the console's ``--router``/``--certs`` options (:func:`network_argv`), in
    place of ``--connect`` when they name a router. A busy port is an error naming it; what was
    started is stopped if anything fails."""
    from pneuma.server.access.tokens import TokenStore
    from pneuma.server.home import tokens_path
    from pneuma.server.service import check_port_free

    check_port(port)
    check_port_free(host, port)
    store = TokenStore(tokens_path())
    operator = store.create("operator", "up-operator")
    monitor = store.create("monitor", "up-monitor")
    deadline = time.monotonic() + READY_TIMEOUT_S
    children: list[Child] = []
    try:
        if robot is not None:
            children.append(Child("robot", [*PNEUMA, *robot]))
        network = network or []
        joins = [] if "--router" in network else ["--connect", endpoint]
        server_argv = [*PNEUMA, "server", *joins, *network, "--host", host, "--port", str(port)]
        if tls is not None:  # HTTPS (pneuma.server.tls.TlsFiles)
            server_argv += ["--tls", "--cert", str(tls.cert), "--key", str(tls.key)]
        children.append(Child("server", server_argv))
        for c in children:
            c.wait_ready(deadline)
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        base = f"{'http' if tls is None else 'https'}://{shown}:{port}"
        _wait_console(base, operator, robot_id, deadline, children, tls)
        return Stack(children, base, robot_id, operator, monitor, endpoint)
    except BaseException:
        for c in reversed(children):
            c.stop()
        raise


def start_sim_stack(
    port: int,
    host: str = "127.0.0.1",
    robot_id: str = "arm1",
    zenoh_listen: str = ENDPOINT_TEXT,
    instrument: str = "wrist-forceps",
    robot_args: list[str] | None = None,
    tls: Any = None,
    servo_timeout_ms: float = CONSOLE_SERVO_TIMEOUT_MS,
    network: tuple[list[str], list[str]] = ([], []),
) -> Stack:
    """A simulated ``pneuma robot`` listening on ``zenoh_listen`` (with ``robot_args``) and a console
    on it, ready. Its servo watchdog is :data:`CONSOLE_SERVO_TIMEOUT_MS` unless told. ``network``:
    the robot's and the console's ``--router``/``--certs`` options; with a router the robot joins it
    and listens nowhere."""
    from pneuma.server.service import check_port_free

    check_id(robot_id)
    check_port(port)
    check_port_free(host, port)  # a busy HTTP port is named before a busy Zenoh one
    robot_net, console_net = network
    where = ["--listen", zenoh_listen]
    if "--router" in robot_net:
        where = []
    else:
        zp = endpoint_host_port(zenoh_listen)
        if zp is None:
            raise ParameterError(f"--zenoh-listen {zenoh_listen!r}: expected tcp/HOST:PORT")
        try:
            check_port_free(*zp)
        except ParameterError:
            raise ParameterError(
                f"Zenoh port {zp[1]} on {zp[0]} is not free; choose another with --zenoh-listen tcp/HOST:PORT"
            ) from None
    robot = [
        "robot", "--id", robot_id, *where, *robot_net, "--instrument", instrument,
        "--servo-timeout-ms", f"{servo_timeout_ms:g}", *(robot_args or []),
    ]  # fmt: skip
    return start_console(zenoh_listen, port, robot_id, host, robot=robot, tls=tls, network=console_net)
