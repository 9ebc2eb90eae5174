"""``pneuma bench console``: the console's speed on this machine, measured on a real stack.

Starts ``pneuma up`` as a user would (its own PNEUMA_HOME and ports) and reports medians:
- ``ready_s``: from starting ``pneuma up`` to its two URLs printed (the issue's bar: 10 s);
- ``api_state_ms`` and ``api_command_ms``: GET state and a command (enable) through the HTTP API;
- ``scene_hz``: frames the scene sends per second with one monitor page open (with none it computes
  none) (the bar: 30 Hz);
- ``monitor_slowdown``: the robot's p99 loop lateness and the scene rate with ``monitors`` stream
  clients reading state at 20 Hz, as ratios to none (a slow monitor must not slow the robot);
- ``input_to_applied_p99_ms``: with the monitors on, pivot targets put through the HTTP API at 50 Hz
  (as a gamepad page posts), each stamped ``made_ms`` by the client: made to taken by the robot, as
  the robot measured it (``/api/stats``), and the scene's ``robot_to_scene`` age meanwhile (the bar:
  20 ms input-to-applied; docs/console.md, "Latency"). No browser: the HTTP client's figure.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from dataclasses import asdict, dataclass, field
from typing import Any


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class ConsoleBench:
    ready_s: float
    api_state_ms: float
    api_state_p99_ms: float
    api_command_ms: float
    scene_hz: float
    scene_hz_with_monitors: float
    robot_p99_lateness_ms: float
    robot_p99_lateness_with_monitors_ms: float
    monitors: int
    input_to_applied_p50_ms: float = math.nan
    input_to_applied_p99_ms: float = math.nan
    robot_to_scene_p50_ms: float = math.nan
    robot_to_scene_p99_ms: float = math.nan
    latency_samples: int = 0
    ready_samples: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class Up:
    """``pneuma up`` started as a user would, with its own PNEUMA_HOME and free ports."""

    def __init__(self, home: str) -> None:
        self.port, self.zport = _free_port(), _free_port()
        env = dict(os.environ, PNEUMA_HOME=home, PYTHONUNBUFFERED="1")
        argv = [sys.executable, "-m", "pneuma.robot.cli.main", "up", "--port", str(self.port)]
        argv += ["--zenoh-listen", f"tcp/127.0.0.1:{self.zport}"]
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
        )
        self.urls: dict[str, str] = {}
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            role, _, url = line.strip().partition(": ")
            self.urls[role] = url
            if "operator" in self.urls and "monitor" in self.urls:
                break
        self.ready_s = time.monotonic() - self.t0
        if len(self.urls) < 2:
            raise RuntimeError(f"pneuma up exited ({self.proc.wait()}) without printing its URLs")
        self.token = self.urls["operator"].split("token=", 1)[1]
        self.base = f"http://127.0.0.1:{self.port}"
        self.zenoh_endpoint = f"tcp/127.0.0.1:{self.zport}"

    def call(self, method: str, path: str) -> Any:
        req = urllib.request.Request(
            self.base + path, method=method, data=b"{}" if method != "GET" else None,
            headers={"Authorization": f"Bearer {self.token}", "Content-Type": "application/json"},
        )  # fmt: skip
        with urllib.request.urlopen(req, timeout=10) as r:
            return json.loads(r.read())

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def _scene_hz(up: Up, seconds: float) -> tuple[float, float]:
    """Scene frames per second, and the robot's p99 loop lateness (ms) over the window."""
    a = up.call("GET", "/api/stats")["robots"]["arm1"]
    t0 = time.monotonic()
    time.sleep(seconds)
    b = up.call("GET", "/api/stats")["robots"]["arm1"]
    hz = (b["scene_frames"] - a["scene_frames"]) / (time.monotonic() - t0)
    timing = b.get("robot_timing") or {}
    return hz, 1e3 * float(timing.get("lateness_p99_s", float("nan")))


def _monitors(up: Up, n: int, stop: threading.Event) -> list[threading.Thread]:
    from websockets.sync.client import connect

    def reader() -> None:
        url = f"ws://127.0.0.1:{up.port}/api/robots/arm1/stream?hz=20&token={up.token}"
        with connect(url) as ws:
            while not stop.is_set():
                ws.recv(timeout=5)

    threads = [threading.Thread(target=reader, daemon=True) for _ in range(n)]
    for t in threads:
        t.start()
    return threads


def _page(up: Up) -> subprocess.Popen[str]:
    """One monitor page (server/page_load.py, in a process of its own), open until terminated."""
    argv = [sys.executable, "-m", "pneuma.server.page_load", "--ws", f"ws://127.0.0.1:{up.port}"]
    proc = subprocess.Popen(
        [*argv, "--token", up.token, "--monitors", "1", "--seconds", "86400"],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    if proc.stdout.readline().strip() != "ready":
        raise RuntimeError(f"the monitor page did not connect (exit {proc.wait()})")
    return proc


LATENCY_PUT_HZ = 50.0
"""How often the latency phase puts a pivot target: a gamepad page's poll rate."""


def pivot_ready(up: Up) -> Any:
    """The console's robot, driven as an operator would before streaming: take control, enable,
    home, register the RCM at the tip, pivot mode (a :class:`ConsoleRobot`)."""
    from pneuma.robot.client.http_client import ConsoleRobot

    arm = ConsoleRobot(up.base, up.token)
    arm.take_control()
    arm.enable()
    arm.home(timeout_s=60)
    arm.register_rcm(wait_still_s=30)
    arm.set_mode("pivot")
    return arm


def _latency(up: Up, window_s: float, out: Any) -> dict[str, Any]:
    """Home, register the RCM, pivot; put targets at :data:`LATENCY_PUT_HZ` (a 2 deg yaw sinusoid at
    100 mm) for ``window_s``; the console's latency figures in ms (NaN where it has none)."""
    from pneuma.robot.client.base import RobotRefusedError
    from pneuma.robot.client.http_client import ConsoleRobot

    arm = ConsoleRobot(up.base, up.token)
    arm.take_control()
    arm.home(timeout_s=60)
    arm.register_rcm(wait_still_s=30)
    arm.set_mode("pivot")
    out(f"  putting pivot targets at {LATENCY_PUT_HZ:g} Hz for {window_s:g} s")
    t0 = next_put = time.monotonic()
    while (now := time.monotonic()) - t0 < window_s:
        try:
            arm.servo_pivot(math.radians(2.0) * math.sin(2 * math.pi * 0.5 * (now - t0)), 0.0, 0.10)
        except RobotRefusedError as exc:  # the robot left pivot mode (a stalled stream): enter again
            out(f"  pivot target refused ({exc}); pivot mode again")
            arm.set_mode("pivot")
        next_put += 1.0 / LATENCY_PUT_HZ
        time.sleep(max(0.0, next_put - time.monotonic()))
    time.sleep(0.3)  # the robot's timing (10 Hz) carries the last of them
    stats = up.call("GET", "/api/stats")["robots"]["arm1"]
    arm.set_mode("hold")
    nan = {"p50_s": math.nan, "p99_s": math.nan, "count": 0}
    applied, scene = stats.get("input_to_applied") or nan, stats.get("robot_to_scene") or nan
    return {
        "input_to_applied_p50_ms": 1e3 * applied["p50_s"],
        "input_to_applied_p99_ms": 1e3 * applied["p99_s"],
        "robot_to_scene_p50_ms": 1e3 * scene["p50_s"],
        "robot_to_scene_p99_ms": 1e3 * scene["p99_s"],
        "latency_samples": applied["count"],
    }


def run(repeats: int = 3, window_s: float = 5.0, monitors: int = 8, out: Any = print) -> ConsoleBench:
    ready = []
    with tempfile.TemporaryDirectory(prefix="pneuma-bench-") as home:
        for i in range(max(1, repeats) - 1):  # the cold starts (the last start stays up for the rest)
            up = Up(home)
            ready.append(up.ready_s)
            out(f"  start {i + 1}: ready in {up.ready_s:.1f} s")
            up.stop()
        up = Up(home)
        ready.append(up.ready_s)
        out(f"  start {len(ready)}: ready in {up.ready_s:.1f} s")
        page: subprocess.Popen[str] | None = None
        try:
            up.call("POST", "/api/robots/arm1/lease")
            state_ms = []
            for _ in range(200):
                t = time.perf_counter()
                up.call("GET", "/api/robots/arm1/state")
                state_ms.append(1e3 * (time.perf_counter() - t))
            cmd_ms = []
            for _ in range(20):
                t = time.perf_counter()
                up.call("POST", "/api/robots/arm1/enable")
                cmd_ms.append(1e3 * (time.perf_counter() - t))
            out("  API timed; measuring the scene alone (one monitor page open) ...")
            page = _page(up)
            hz0, late0 = _scene_hz(up, window_s)
            stop = threading.Event()
            threads = _monitors(up, monitors, stop)
            out(f"  ... and with {monitors} monitors streaming state")
            time.sleep(1.0)
            hz1, late1 = _scene_hz(up, window_s)
            latency = _latency(up, window_s, out)
            stop.set()
            for th in threads:
                th.join(timeout=6)
            up.call("POST", "/api/robots/arm1/disable")
        finally:
            if page is not None:
                page.terminate()
            up.stop()
    state_sorted = sorted(state_ms)
    return ConsoleBench(
        ready_s=statistics.median(ready),
        api_state_ms=statistics.median(state_ms),
        api_state_p99_ms=state_sorted[int(0.99 * (len(state_sorted) - 1))],
        api_command_ms=statistics.median(cmd_ms),
        scene_hz=hz0,
        scene_hz_with_monitors=hz1,
        robot_p99_lateness_ms=late0,
        robot_p99_lateness_with_monitors_ms=late1,
        monitors=monitors,
        **latency,
        ready_samples=ready,
    )
