"""``pneuma bench console --monitors N``: the console's fan-out, with real WebSocket clients of its pages.

Starts ``pneuma up`` as a user would and measures, on the console's process (``pneuma server``):

1. **idle**: its CPU share of one core with no page and no stream open (the robot idle);
2. **alone**: the operator takes the lease, homes, registers the RCM and puts pivot targets through
   ``PUT /pivot`` at 50 Hz (a 2 deg yaw sinusoid at 100 mm, as a gamepad page posts) with the
   operator's page open: each request's round trip (p50/p99), the operator page's scene updates/s;
3. **loaded** (``N`` > 0): the same with ``N`` monitor pages and ``N`` API state streams (20 Hz) open:
   every page's scene updates/s (median and least), the operator's latency as a ratio to alone.

In each phase the console's CPU share and the robot's loop (real-time ratio, lateness p99, from its
``timing`` in ``/api/stats``, read once a second: the median). The pages and streams are
:mod:`pneuma.server.page_load` clients in a process of their own (viser's protocol, no browser: fifty
Chromiums do not fit on this host); the operator's requests are timed here.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import psutil
from pneuma.server.bench import Up, pivot_ready

PUT_HZ = 50.0
"""How often the operator puts a pivot target (a gamepad page's poll rate)."""


@dataclass
class Phase:
    """One phase's figures (NaN where a phase has none)."""

    console_cpu_pct: float
    clients_cpu_pct: float = math.nan
    """The page and stream clients' process (on the same host: what they take, the console lacks)."""
    put_p50_ms: float = math.nan
    put_p99_ms: float = math.nan
    puts: int = 0
    operator_hz: float = math.nan
    monitor_hz_median: float = math.nan
    monitor_hz_min: float = math.nan
    monitor_hz_max: float = math.nan
    stream_hz_median: float = math.nan
    monitor_kib_s: float = math.nan
    robot_realtime_ratio: float = math.nan
    robot_lateness_p99_ms: float = math.nan
    client_errors: list[str] = field(default_factory=list)


@dataclass
class FanoutBench:
    monitors: int
    window_s: float
    idle: Phase
    alone: Phase
    loaded: Phase | None
    load_average: list[float]

    @property
    def put_p99_ratio(self) -> float:
        return math.nan if self.loaded is None else self.loaded.put_p99_ms / self.alone.put_p99_ms

    def as_dict(self) -> dict[str, Any]:
        """The figures, a phase's missing ones (NaN) as null (JSON has no NaN)."""
        return _nulls({**asdict(self), "put_p99_ratio": self.put_p99_ratio})


def _nulls(x: Any) -> Any:
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, dict):
        return {k: _nulls(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_nulls(v) for v in x]
    return x


def console_process(up: Up) -> psutil.Process:
    """``pneuma up``'s console child (``pneuma server``)."""
    for child in psutil.Process(up.proc.pid).children(recursive=True):
        with_args = child.cmdline()
        if "server" in with_args and "pneuma.robot.cli.main" in with_args:
            return child
    raise RuntimeError("pneuma up has no pneuma server child")


class CpuMeter:
    """A process's CPU time per wall-clock second, in % of one core, between start() and pct()."""

    def __init__(self, proc: psutil.Process) -> None:
        self.proc = proc
        self.t0 = self.c0 = 0.0

    def _cpu(self) -> float:
        t = self.proc.cpu_times()
        return float(t.user + t.system)

    def start(self) -> None:
        self.t0, self.c0 = time.monotonic(), self._cpu()

    def pct(self) -> float:
        return 100.0 * (self._cpu() - self.c0) / max(1e-9, time.monotonic() - self.t0)


def _robot_timing(up: Up) -> tuple[float, float]:
    t = up.call("GET", "/api/stats")["robots"]["arm1"].get("robot_timing") or {}
    return float(t.get("realtime_ratio", math.nan)), 1e3 * float(t.get("lateness_p99_s", math.nan))


class Load:
    """Pages and streams in a :mod:`pneuma.server.page_load` process, for ``seconds`` once ready."""

    def __init__(self, up: Up, monitors: int, seconds: float) -> None:
        argv = [sys.executable, "-m", "pneuma.server.page_load", "--ws", f"ws://127.0.0.1:{up.port}"]
        argv += ["--token", up.token, "--monitors", str(monitors), "--streams", str(monitors)]
        argv += ["--seconds", str(seconds), "--operator"]
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True, env=dict(os.environ))
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().strip()
        if line != "ready":
            raise RuntimeError(f"the page clients did not connect ({line!r}, exit {self.proc.wait()})")

    def result(self) -> dict[str, Any]:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        self.proc.wait(30)
        return dict(json.loads(line))


def _drive(up: Up, seconds: float, out: Any) -> list[float]:
    """Pivot targets at :data:`PUT_HZ` for ``seconds``; each request's round trip (ms)."""
    from pneuma.robot.client.base import RobotRefusedError
    from pneuma.robot.client.http_client import ConsoleRobot

    arm = ConsoleRobot(up.base, up.token)
    times: list[float] = []
    t0 = next_put = time.monotonic()
    while (now := time.monotonic()) - t0 < seconds:
        try:
            t = time.perf_counter()
            arm.servo_pivot(math.radians(2.0) * math.sin(2 * math.pi * 0.5 * (now - t0)), 0.0, 0.10)
            times.append(1e3 * (time.perf_counter() - t))
        except RobotRefusedError as exc:  # the robot left pivot mode (a stalled stream): enter again
            out(f"  pivot target refused ({exc}); pivot mode again")
            arm.set_mode("pivot")
        next_put += 1.0 / PUT_HZ
        time.sleep(max(0.0, next_put - time.monotonic()))
    return times


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))] if s else math.nan


def _phase(up: Up, cpu: CpuMeter, monitors: int, window_s: float, out: Any) -> Phase:
    load = Load(up, monitors, window_s)
    done = threading.Event()
    put_ms: list[float] = []

    def drive() -> None:
        put_ms.extend(_drive(up, window_s, out))
        done.set()

    clients = CpuMeter(psutil.Process(load.proc.pid))
    cpu.start()
    clients.start()
    th = threading.Thread(target=drive, daemon=True)
    th.start()
    timings = []
    while th.is_alive():  # the robot's timing (a window of its own) once a second: the median
        th.join(1.0)
        timings.append(_robot_timing(up))
    pct, clients_pct = cpu.pct(), clients.pct()
    rtr = statistics.median(t[0] for t in timings)
    late = statistics.median(t[1] for t in timings)
    r = load.result()
    mon = r["monitor_hz"]
    return Phase(
        console_cpu_pct=pct,
        clients_cpu_pct=clients_pct,
        put_p50_ms=_pct(put_ms, 0.5),
        put_p99_ms=_pct(put_ms, 0.99),
        puts=len(put_ms),
        operator_hz=r["operator_hz"] if r["operator_hz"] is not None else math.nan,
        monitor_hz_median=statistics.median(mon) if mon else math.nan,
        monitor_hz_min=min(mon) if mon else math.nan,
        monitor_hz_max=max(mon) if mon else math.nan,
        stream_hz_median=statistics.median(r["stream_hz"]) if r["stream_hz"] else math.nan,
        monitor_kib_s=statistics.median(r["monitor_kib_s"]) if r["monitor_kib_s"] else math.nan,
        robot_realtime_ratio=rtr,
        robot_lateness_p99_ms=late,
        client_errors=r["errors"],
    )


def run(monitors: int, window_s: float = 10.0, out: Any = print) -> FanoutBench:

    with tempfile.TemporaryDirectory(prefix="pneuma-bench-") as home:
        up = Up(home)
        try:
            cpu = CpuMeter(console_process(up))
            time.sleep(3.0)  # the start's own work done
            out(f"  console idle, no page, for {window_s:g} s")
            cpu.start()
            time.sleep(window_s)
            rtr, late = _robot_timing(up)
            idle = Phase(console_cpu_pct=cpu.pct(), robot_realtime_ratio=rtr, robot_lateness_p99_ms=late)
            arm = pivot_ready(up)
            out(f"  operator alone: its page, pivot targets at {PUT_HZ:g} Hz for {window_s:g} s")
            alone = _phase(up, cpu, 0, window_s, out)
            loaded = None
            if monitors > 0:
                out(f"  with {monitors} monitor pages and {monitors} API streams")
                loaded = _phase(up, cpu, monitors, window_s, out)
            arm.set_mode("hold")
            arm.disable()
        finally:
            up.stop()
    return FanoutBench(monitors, window_s, idle, alone, loaded, list(os.getloadavg()))


def table(r: FanoutBench) -> list[str]:
    """The figures as the bench prints them."""
    rows = [
        f"load average {' '.join(f'{x:.2f}' for x in r.load_average)}; {r.window_s:g} s a phase",
        f"idle (no page)      console {r.idle.console_cpu_pct:5.1f} % of a core (target 5 %); robot "
        f"real-time {r.idle.robot_realtime_ratio:.3f}, lateness p99 {r.idle.robot_lateness_p99_ms:.2f} ms",
    ]
    phases = [("alone", r.alone)] + ([(f"{r.monitors} monitors", r.loaded)] if r.loaded else [])
    for name, p in phases:
        assert p is not None
        rows.append(
            f"{name:<19} console {p.console_cpu_pct:5.1f} % (clients {p.clients_cpu_pct:.0f} %); "
            f"PUT /pivot p50 {p.put_p50_ms:.1f} ms p99 "
            f"{p.put_p99_ms:.1f} ms ({p.puts}); operator page {p.operator_hz:.1f} updates/s; robot "
            f"real-time {p.robot_realtime_ratio:.3f}, lateness p99 {p.robot_lateness_p99_ms:.2f} ms"
        )
        if name != "alone":
            rows.append(
                f"{'':<19} monitor pages {p.monitor_hz_median:.1f} updates/s median, {p.monitor_hz_min:.1f} "
                f"least, {p.monitor_hz_max:.1f} most (target 20); {p.monitor_kib_s:.0f} KiB/s a page; "
                f"API streams {p.stream_hz_median:.1f} Hz; PUT p99 x{r.put_p99_ratio:.2f} of alone "
                "(target 1.5)"
            )
        if p.client_errors:
            rows.append(f"{'':<19} client errors: {'; '.join(p.client_errors[:3])}")
    return rows
