"""``pneuma bench robot``: what a running ``pneuma robot`` costs and how well it keeps time.

Starts a real ``pneuma robot`` process (sim IO, its own PNEUMA_HOME, a free loopback port) per rate
and run, and measures, per case, over a window after a warm-up:

- ``cpu_pct``: the process's CPU time (every thread, ``/proc/<pid>/stat`` utime + stime) over the
  window's wall time, in % of one core;
- ``lateness_p50/p99/max_ms``, ``realtime_ratio``, ``missed``: from the robot's own ``timing``
  messages received in the window (p50: the median of the messages' 2 s windows; p99 and max: the
  worst; missed: deadlines missed during the window; real-time ratio: ticks counted over ticks due
  between the window's first and last timing message);

for the cases ``idle`` (DISABLED, nobody subscribed but this bench on ``timing``) and ``pivot``
(a client on every key, as the console is: take control, enable, home, register the RCM, pivot
mode, and a pivot stream circling about the RCM), at each rate. Medians and spread over runs.
"""

from __future__ import annotations

import contextlib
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
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import zenoh
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.node.config import client_config

ROBOT_ID = "arm1"
RATES_HZ = (1000.0, 2000.0)
CASES = ("idle", "pivot")
TARGET_HZ = 50.0
"""How often the circling target moves (the client's ``move_pivot`` rate); the client sends each new
target at once and resends the latest at its stream rate (100 Hz, the console's): about 150
setpoints a second reach the robot."""
PIVOT_AMPLITUDE_RAD = math.radians(8.0)
PIVOT_HZ = 0.25
INSERTION_M = 0.05
"""How deep the stream inserts the tool before it circles (pivoting needs the minimum depth)."""
SERVO_TIMEOUT_MS = 250.0
"""The robot's servo watchdog here, as every test robot on this shared host runs (the default 50 ms
drops a stream starved for a moment to hold, and the pivot case would measure hold)."""
LATENESS_WINDOW_S = 2.0
"""The robot's timing messages describe the last 2 s: only those received this long into a
measurement window are counted, so that none describes the time before it."""


@dataclass
class RunSample:
    """One case, one run."""

    cpu_pct: float
    lateness_p50_ms: float | None
    lateness_p99_ms: float | None
    lateness_max_ms: float | None
    missed: int | None
    realtime_ratio: float | None
    timing_messages: int
    end_state: str
    """What the robot was doing at the end of the window (a pivot case must still be pivoting)."""


@dataclass
class CaseResult:
    case: str
    rate_hz: float
    runs: list[RunSample] = field(default_factory=list)

    def _values(self, name: str) -> list[float]:
        return [float(v) for r in self.runs if (v := getattr(r, name)) is not None]

    def median(self, name: str) -> float | None:
        vals = self._values(name)
        return statistics.median(vals) if vals else None

    def spread(self, name: str) -> tuple[float, float] | None:
        vals = self._values(name)
        return (min(vals), max(vals)) if vals else None

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"case": self.case, "rate_hz": self.rate_hz}
        for name in METRICS:
            out[name] = {"median": self.median(name), "spread": self.spread(name)}
        out["runs"] = [asdict(r) for r in self.runs]
        return out


METRICS = ("cpu_pct", "lateness_p50_ms", "lateness_p99_ms", "lateness_max_ms", "missed", "realtime_ratio")


@dataclass
class RobotBench:
    cases: list[CaseResult]
    runs: int
    window_s: float
    warmup_s: float
    load_before: tuple[float, float, float]
    load_after: tuple[float, float, float]
    notes: list[str]

    def as_dict(self) -> dict[str, Any]:
        return {
            "what": "a pneuma robot process (sim IO): CPU share of one core and its loop's timing",
            "runs": self.runs,
            "window_s": self.window_s,
            "warmup_s": self.warmup_s,
            "load_before": list(self.load_before),
            "load_after": list(self.load_after),
            "cases": [c.as_dict() for c in self.cases],
            "notes": self.notes,
        }


def loadavg() -> tuple[float, float, float]:
    with open("/proc/loadavg") as f:
        a, b, c = (float(x) for x in f.read().split()[:3])
    return a, b, c


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of every thread of ``pid`` so far (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Robot:
    """A ``pneuma robot`` process on a loopback port, started as a user would."""

    def __init__(self, rate_hz: float, home: str) -> None:
        self.endpoint = f"tcp/127.0.0.1:{_free_port()}"
        argv = [sys.executable, "-m", "pneuma.robot.cli.main", "robot", "--id", ROBOT_ID]
        argv += ["--rate-hz", f"{rate_hz:g}", "--listen", self.endpoint]
        argv += ["--servo-timeout-ms", f"{SERVO_TIMEOUT_MS:g}"]
        env = dict(os.environ, PNEUMA_HOME=home, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self._err: deque[str] = deque(maxlen=40)
        assert self.proc.stdout is not None and self.proc.stderr is not None
        threading.Thread(target=self._err.extend, args=(self.proc.stderr,), daemon=True).start()
        for line in self.proc.stdout:
            if ": ready" in line:
                break
        else:
            code = self.proc.wait()
            time.sleep(0.2)  # the rest of its stderr
            raise RuntimeError(f"pneuma robot exited ({code}) before it was ready: {''.join(self._err)}")
        threading.Thread(target=self.proc.stdout.read, daemon=True).start()  # keep its pipe drained

    @property
    def pid(self) -> int:
        return self.proc.pid

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class _TimingListener:
    """The robot's ``timing`` messages with their arrival times, on a session of its own."""

    def __init__(self, endpoint: str) -> None:
        self.session = zenoh.open(client_config(endpoint))
        self.messages: list[tuple[float, dict[str, Any]]] = []
        self._lock = threading.Lock()
        self._sub = self.session.declare_subscriber(P.key(ROBOT_ID, P.TIMING), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        with contextlib.suppress(ValueError):
            msg = json.loads(sample.payload.to_bytes())
            with self._lock:
                self.messages.append((time.monotonic(), msg))

    def between(self, t0: float, t1: float) -> list[tuple[float, dict[str, Any]]]:
        with self._lock:
            return [(t, m) for t, m in self.messages if t0 <= t <= t1]

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self.session.close()


def _field(msg: dict[str, Any], *names: str) -> float | None:
    for n in names:
        if n in msg:
            return float(msg[n])
    return None


def _measure(
    robot: _Robot, timing: _TimingListener, window_s: float, rate_hz: float, state: Callable[[], str]
) -> RunSample:
    c0, t0 = cpu_seconds(robot.pid), time.monotonic()
    time.sleep(window_s)
    c1, t1 = cpu_seconds(robot.pid), time.monotonic()
    return summarise(timing.between(t0, t1), t0, 100.0 * (c1 - c0) / (t1 - t0), window_s, rate_hz, state())


def summarise(
    msgs: list[tuple[float, dict[str, Any]]],
    t0: float,
    cpu_pct: float,
    window_s: float,
    rate_hz: float,
    end_state: str,
) -> RunSample:
    """One case's sample from the timing messages (arrival time, fields) received in a window that
    began at ``t0``: lateness from those that describe only the window (2 s in, or half of it), the
    deadlines missed and the ticks run between its first and last message (old field names read
    too: a robot from before the pacer's statistics)."""
    late = [m for t, m in msgs if t >= t0 + min(LATENESS_WINDOW_S, window_s / 2)]

    def worst(*names: str) -> float | None:
        vals = [v for m in late if (v := _field(m, *names)) is not None]
        return 1e3 * max(vals) if vals else None

    p50s = [v for m in late if (v := _field(m, "lateness_p50_s")) is not None]
    missed = ratio = None
    if len(msgs) >= 2:
        (ta, a), (tb, b) = msgs[0], msgs[-1]
        missed = int(b["missed_deadlines"]) - int(a["missed_deadlines"])
        ratio = (int(b["ticks"]) - int(a["ticks"])) / ((tb - ta) * rate_hz) if tb > ta else None
    return RunSample(
        cpu_pct=cpu_pct,
        lateness_p50_ms=1e3 * statistics.median(p50s) if p50s else None,
        lateness_p99_ms=worst("lateness_p99_s", "p99_lateness_s"),
        lateness_max_ms=worst("lateness_max_s", "max_lateness_s"),
        missed=missed,
        realtime_ratio=ratio,
        timing_messages=len(msgs),
        end_state=end_state,
    )


@contextlib.contextmanager
def _pivot_stream(endpoint: str) -> Iterator[Callable[[], str]]:
    """A commander on every key, as the console is, streaming a pivot circle (``TARGET_HZ``)."""
    from pneuma.robot.client.zenoh_client import ZenohRobot

    with ZenohRobot(ROBOT_ID, endpoint=endpoint, name="bench", timeout_s=15.0) as arm:
        arm.take_control()
        arm.enable()
        arm.home(timeout_s=30.0)
        arm.register_rcm(wait_still_s=30.0)
        arm.set_mode("pivot")
        time.sleep(0.3)  # its pivot setpoint published
        start = arm.pivot_now()
        stop = threading.Event()
        errors: list[str] = []

        def stream() -> None:
            t0 = time.monotonic()
            while not stop.wait(1.0 / TARGET_HZ):
                t = time.monotonic() - t0
                a = 2 * math.pi * PIVOT_HZ * t
                w = PIVOT_AMPLITUDE_RAD * min(1.0, t / 2.0)
                try:
                    arm.servo_pivot(start[0] + w * math.cos(a), start[1] + w * math.sin(a), INSERTION_M)
                except Exception as exc:  # the robot left pivot mode: say so in the result
                    errors.append(str(exc))
                    return

        th = threading.Thread(target=stream, name="bench-pivot-stream", daemon=True)
        th.start()

        def state() -> str:
            if errors:
                return f"stream stopped: {errors[0]}"
            st = arm.view().operating_state
            return "unheard" if st is None else f"{st.state.value} {st.mode.value}"

        try:
            yield state
        finally:
            stop.set()
            th.join(timeout=2.0)
            with contextlib.suppress(Exception):
                arm.disable()
            arm.release_control()


def run(
    runs: int = 3,
    window_s: float = 4.0,
    warmup_s: float = 2.0,
    rates_hz: tuple[float, ...] = RATES_HZ,
    out: Callable[[str], None] = print,
) -> RobotBench:
    """Each run starts one robot per rate, measures it idle, then pivot-streaming."""
    if runs < 1 or window_s < 1.0 or warmup_s < 0.0:
        raise ValueError(f"need runs >= 1, window >= 1 s, warm-up >= 0 s; got {runs}, {window_s}, {warmup_s}")
    results = {(c, r): CaseResult(c, r) for r in rates_hz for c in CASES}
    load0 = loadavg()
    saved_home = os.environ.get("PNEUMA_HOME")
    with tempfile.TemporaryDirectory(prefix="pneuma-bench-robot-") as home:
        os.environ["PNEUMA_HOME"] = home  # the client finds what the robot keeps there
        try:
            for k in range(runs):
                for rate in rates_hz:
                    robot = _Robot(rate, home)
                    timing = _TimingListener(robot.endpoint)
                    try:
                        time.sleep(warmup_s)
                        idle = _measure(robot, timing, window_s, rate, lambda: "DISABLED (nobody commanding)")
                        results["idle", rate].runs.append(idle)
                        out(f"  run {k + 1}/{runs} {rate:g} Hz idle: {_brief(idle)}")
                        with _pivot_stream(robot.endpoint) as state:
                            time.sleep(warmup_s)
                            piv = _measure(robot, timing, window_s, rate, state)
                        results["pivot", rate].runs.append(piv)
                        out(f"  run {k + 1}/{runs} {rate:g} Hz pivot: {_brief(piv)}")
                    finally:
                        timing.close()
                        robot.stop()
        finally:
            if saved_home is None:
                os.environ.pop("PNEUMA_HOME", None)
            else:
                os.environ["PNEUMA_HOME"] = saved_home
    cases = list(results.values())
    notes = []
    if all(r.lateness_p50_ms is None for c in cases for r in c.runs):
        notes.append("this robot's timing messages carry no lateness_p50_s: p50 not measured")
    bad = [f"{c.case} {c.rate_hz:g} Hz: {r.end_state}" for c in cases if c.case == "pivot" for r in c.runs]
    bad = [b for b in bad if not b.endswith("ENABLED pivot")]
    if bad:
        notes.append("pivot runs that were not pivoting at the end of their window: " + "; ".join(bad))
    return RobotBench(cases, runs, window_s, warmup_s, load0, loadavg(), notes)


def _brief(r: RunSample) -> str:
    p99 = "n/a" if r.lateness_p99_ms is None else f"{r.lateness_p99_ms:.2f}"
    return f"cpu {r.cpu_pct:.1f} %, p99 {p99} ms, missed {r.missed}, {r.end_state}"


def table(b: RobotBench) -> list[str]:
    """The human table: median [min-max] over runs."""

    def cell(c: CaseResult, name: str, fmt: str) -> str:
        m, s = c.median(name), c.spread(name)
        if m is None or s is None:
            return "n/a"
        return f"{m:{fmt}} [{s[0]:{fmt}}-{s[1]:{fmt}}]"

    la, lb = b.load_before, b.load_after
    cols = [
        ("cpu % core", "cpu_pct", ".1f"),
        ("lateness p50 ms", "lateness_p50_ms", ".3f"),
        ("p99 ms", "lateness_p99_ms", ".2f"),
        ("max ms", "lateness_max_ms", ".1f"),
        ("missed", "missed", ".0f"),
        ("real-time ratio", "realtime_ratio", ".3f"),
    ]
    rows = [[f"{c.case} {c.rate_hz / 1e3:g} kHz"] + [cell(c, n, f) for _, n, f in cols] for c in b.cases]
    head = ["case"] + [h for h, _, _ in cols]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = [
        f"pneuma robot (sim IO), median [min-max] of {b.runs} runs, {b.window_s:g} s windows "
        f"after {b.warmup_s:g} s warm-up; load average {la[0]:.2f} before, {lb[0]:.2f} after"
    ]
    for r in [head, *rows]:
        lines.append(
            "  ".join(r[0].ljust(widths[0]) if i == 0 else x.rjust(widths[i]) for i, x in enumerate(r))
        )
    lines += [f"note: {n}" for n in b.notes]
    return lines


def progress_to_stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
