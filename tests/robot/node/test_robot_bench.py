"""pneuma bench robot's arithmetic (pneuma.robot.node.bench): a process's CPU time from /proc, and a
case's figures from the robot's timing messages, new fields or old; the median and spread of runs
and the table. (A whole run starts robots for minutes: not a unit test.)"""

from __future__ import annotations

import os
import time

import pytest
from pneuma.robot.node import bench


def test_cpu_seconds_follow_this_process_work() -> None:
    c0 = bench.cpu_seconds(os.getpid())
    t = time.thread_time()
    while time.thread_time() - t < 0.3:
        pass
    assert bench.cpu_seconds(os.getpid()) - c0 >= 0.2  # clock ticks of 10 ms


def _msg(ticks: int, missed: int, p50: float, p99: float, worst: float) -> dict[str, float]:
    return {
        "ticks": ticks,
        "missed_deadlines": missed,
        "lateness_p50_s": p50,
        "lateness_p99_s": p99,
        "lateness_max_s": worst,
        "realtime_ratio": 1.0,
    }


def test_a_window_s_figures_from_its_timing_messages() -> None:
    t0 = 100.0
    # at 1 kHz, one message every 0.1 s; the loop runs at 0.9 of real time and misses 5 a second
    msgs = [
        (t0 + 0.1 * k, _msg(1000 + 90 * k, 7 + k // 2, 1e-4 * (1 + k % 3), 2e-3 + 1e-4 * k, 5e-3))
        for k in range(40)
    ]
    msgs[5][1]["lateness_max_s"] = 0.5  # within the first 2 s: it describes time before the window
    r = bench.summarise(msgs, t0, 12.5, 4.0, 1000.0, "DISABLED")
    assert r.realtime_ratio == pytest.approx(0.9)
    assert r.missed == 19
    assert r.lateness_max_ms == pytest.approx(5.0)
    assert r.lateness_p99_ms == pytest.approx(1e3 * (2e-3 + 1e-4 * 39))
    assert r.lateness_p50_ms == pytest.approx(0.2)
    assert r.cpu_pct == 12.5 and r.timing_messages == 40 and r.end_state == "DISABLED"


def test_old_timing_fields_are_read_and_a_missing_p50_is_none() -> None:
    msgs = [
        (
            10.0 + k,
            {"ticks": 1000 * k, "missed_deadlines": 0, "p99_lateness_s": 0.001, "max_lateness_s": 0.002},
        )
        for k in range(5)
    ]
    r = bench.summarise(msgs, 10.0, 50.0, 4.0, 1000.0, "ENABLED pivot")
    assert r.lateness_p50_ms is None
    assert r.lateness_p99_ms == pytest.approx(1.0) and r.lateness_max_ms == pytest.approx(2.0)
    assert r.realtime_ratio == pytest.approx(1.0) and r.missed == 0


def test_median_spread_and_table() -> None:
    case = bench.CaseResult("idle", 1000.0)
    for cpu in (12.0, 20.0, 15.0):
        case.runs.append(bench.RunSample(cpu, None, 1.0, 2.0, 3, 1.0, 10, "DISABLED"))
    assert case.median("cpu_pct") == 15.0 and case.spread("cpu_pct") == (12.0, 20.0)
    assert case.median("lateness_p50_ms") is None
    result = bench.RobotBench([case], 3, 4.0, 2.0, (1.0, 1.0, 1.0), (2.0, 2.0, 2.0), [])
    lines = bench.table(result)
    assert "idle 1 kHz" in lines[-1] and "15.0 [12.0-20.0]" in lines[-1] and "n/a" in lines[-1]
    assert result.as_dict()["cases"][0]["cpu_pct"] == {"median": 15.0, "spread": (12.0, 20.0)}
