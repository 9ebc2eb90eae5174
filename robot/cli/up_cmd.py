"""``pneuma up``: a simulated robot and the console, as two processes, ready to open in a browser."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections import deque
from dataclasses import dataclass

CONSOLE_SERVO_TIMEOUT_MS = 500.0
"""The robot's pivot-stream watchdog under a console: the stream crosses the console process, which
shares a host with the robot and the browsers; 50 ms (the robot's default, for a client beside it)
and even 200 ms trip on this 2-core host's stalls under load. The stream carries a target (itself
inside the limits, approached at the pivot rate limit), not a velocity, so a longer watchdog only
lets the arm finish its approach to the last target before it holds."""
READY_TIMEOUT_S = 30.0
"""Generous: the first start compiles the plant (numba caches it for the next)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from pneuma.robot.cli.robot_cmd import add_calibration_option
    from pneuma.robot.cli.server_cmd import DEFAULT_PORT

    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"HTTP port (default {DEFAULT_PORT})")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    p.add_argument("--id", default="arm1", help="the simulated robot's id (default arm1)")
    p.add_argument(
        "--zenoh-listen",
        default="tcp/127.0.0.1:7447",
        metavar="ENDPOINT",
        help="where the robot listens and the console connects (default tcp/127.0.0.1:7447)",
    )
    p.add_argument("--instrument", choices=["wrist-forceps", "grasper"], default="wrist-forceps")
    add_calibration_option(p)


class Child:
    """A child process whose output is echoed with a prefix and kept for error reports."""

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
            print(f"[{self.name}] {line}", file=sys.stderr, flush=True)

    def wait_ready(self, deadline: float) -> None:
        from pneuma.robot.errors import ParameterError

        while not self.ready.wait(0.05):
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


def _endpoint_port(endpoint: str) -> tuple[str, int] | None:
    try:
        proto, rest = endpoint.split("/", 1)
        host, port = rest.rsplit(":", 1)
        return (host, int(port)) if proto in ("tcp", "udp") else None
    except ValueError:
        return None


def _wait_console(base: str, token: str, robot_id: str, deadline: float, children: list[Child]) -> None:
    from pneuma.robot.errors import ParameterError

    req = urllib.request.Request(f"{base}/api/robots", headers={"Authorization": f"Bearer {token}"})
    while time.monotonic() < deadline:
        for c in children:
            if c.proc.poll() is not None:
                raise ParameterError(f"the {c.name} process exited ({c.proc.returncode})")
        try:
            with urllib.request.urlopen(req, timeout=2) as r:
                robots = {x["id"]: x for x in json.loads(r.read())}
            if robots.get(robot_id, {}).get("online"):
                page = urllib.request.Request(
                    f"{base}/robots/{robot_id}/monitor", headers={"Authorization": f"Bearer {token}"}
                )
                with urllib.request.urlopen(page, timeout=5) as r2:
                    if r2.status == 200:
                        return
        except (urllib.error.URLError, OSError, ValueError):
            pass
        time.sleep(0.1)
    raise ParameterError(f"the console did not bridge robot {robot_id} within {READY_TIMEOUT_S:g} s")


@dataclass
class Stack:
    """A running robot and console, started by :func:`start_stack`."""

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

    def check(self) -> None:
        from pneuma.robot.errors import ParameterError

        for c in self.children:
            if c.proc.poll() is not None:
                raise ParameterError(f"the {c.name} process exited ({c.proc.returncode}); stopping")

    def stop(self) -> None:
        for c in reversed(self.children):  # the console first, so the robot sees its commander go
            c.stop()


def start_stack(
    port: int,
    host: str = "127.0.0.1",
    robot_id: str = "arm1",
    zenoh_listen: str = "tcp/127.0.0.1:7447",
    instrument: str = "wrist-forceps",
    robot_args: list[str] | None = None,
) -> Stack:
    """Start ``pneuma robot`` (simulated) and ``pneuma server`` and wait until the console shows the
    robot; fresh ``up-operator`` and ``up-monitor`` tokens. Stops what it started if anything fails."""
    from pneuma.robot.errors import ParameterError
    from pneuma.robot.protocol import check_robot_id
    from pneuma.server.access.tokens import TokenStore
    from pneuma.server.home import tokens_path
    from pneuma.server.service import check_port_free

    try:
        check_robot_id(robot_id)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if not 1 <= port <= 65535:
        raise ParameterError(f"--port {port} outside [1, 65535]")
    check_port_free(host, port)
    zp = _endpoint_port(zenoh_listen)
    if zp is None:
        raise ParameterError(f"--zenoh-listen {zenoh_listen!r}: expected tcp/HOST:PORT")
    try:
        check_port_free(*zp)
    except ParameterError:
        raise ParameterError(
            f"Zenoh port {zp[1]} on {zp[0]} is not free; choose another with --zenoh-listen tcp/HOST:PORT"
        ) from None
    store = TokenStore(tokens_path())
    operator = store.create("operator", "up-operator")
    monitor = store.create("monitor", "up-monitor")
    py = [sys.executable, "-m", "pneuma.robot.cli.main"]
    deadline = time.monotonic() + READY_TIMEOUT_S
    children: list[Child] = []
    try:
        robot = Child(
            "robot",
            [
                *py, "robot", "--id", robot_id, "--listen", zenoh_listen, "--instrument", instrument,
                "--servo-timeout-ms", f"{CONSOLE_SERVO_TIMEOUT_MS:g}", *(robot_args or []),
            ],
        )  # fmt: skip
        children.append(robot)
        server = Child(
            "server", [*py, "server", "--connect", zenoh_listen, "--host", host, "--port", str(port)]
        )
        children.append(server)
        robot.wait_ready(deadline)
        server.wait_ready(deadline)
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        base = f"http://{shown}:{port}"
        _wait_console(base, operator, robot_id, deadline, children)
        return Stack(children, base, robot_id, operator, monitor, zenoh_listen)
    except BaseException:
        for c in reversed(children):
            c.stop()
        raise


def run(args: argparse.Namespace) -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    from pneuma.robot.cli.robot_cmd import load_calibrations

    load_calibrations(args.calibration)  # a bad file is refused before anything starts
    robot_args = [a for path in args.calibration for a in ("--calibration", str(path.resolve()))]
    stack = start_stack(args.port, args.host, args.id, args.zenoh_listen, args.instrument, robot_args)
    try:
        print(f"operator: {stack.operator_url}", flush=True)
        print(f"monitor: {stack.monitor_url}", flush=True)
        print(
            f"console: {stack.base}/?token={stack.operator_token}  (Ctrl-C stops both)",
            file=sys.stderr,
            flush=True,
        )
        while not stop.wait(0.2):
            stack.check()
        return 0
    finally:
        stack.stop()
        print("pneuma up: stopped", file=sys.stderr, flush=True)
