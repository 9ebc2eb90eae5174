"""The paced loop (pneuma.robot.runtime.loop): ticks on absolute deadlines, catches late ticks up,
counts missed deadlines, and says when it is behind real time. Driven by a simulated clock whose
sleep advances it, so the schedule is exact; one short run on the real clock checks what a tick is
handed."""

from __future__ import annotations

import threading
import time

import pytest
from pneuma.robot.runtime import loop
from pneuma.robot.runtime.loop import Pacer

RATE_HZ = 1000.0
PERIOD_S = 1.0 / RATE_HZ


class FakeClock:
    """Time that moves only when the loop sleeps or a tick spends it."""

    def __init__(self) -> None:
        self.t = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.t += s


def _run(pacer: Pacer, clock: FakeClock, n: int, cost_s: float | list[float] = 0.0) -> list[float]:
    """Run ``n`` ticks, each spending ``cost_s`` (or its own entry of the list); the tick times."""
    stop = threading.Event()
    seen: list[float] = []

    def tick(now: float) -> None:
        seen.append(now)
        clock.t += cost_s[len(seen) - 1] if isinstance(cost_s, list) else cost_s
        if len(seen) == n:
            stop.set()

    pacer.run(tick, stop)
    return seen


def test_on_time_ticks_start_at_their_deadlines_and_report_real_time() -> None:
    clock = FakeClock()
    pacer = Pacer(RATE_HZ, clock=clock, sleep=clock.sleep)
    start = clock.t
    seen = _run(pacer, clock, 3000, cost_s=0.2 * PERIOD_S)
    assert seen == pytest.approx([start + k * PERIOD_S for k in range(3000)], abs=1e-9)
    # one sleep per tick, of the rest of the period: no chunked sleeping, no spinning
    assert len(clock.sleeps) == 2999
    assert clock.sleeps[1:] == pytest.approx([0.8 * PERIOD_S] * 2998, abs=1e-9)
    s = pacer.stats()
    assert s.ticks == 3000 and s.missed_deadlines == 0
    assert s.realtime_ratio == pytest.approx(1.0, abs=1e-3)
    assert s.lateness_max_s == pytest.approx(0.0, abs=1e-9)
    assert s.period_s == pytest.approx(PERIOD_S, rel=1e-9)
    assert not s.behind


def test_a_late_tick_is_caught_up_back_to_back_and_its_misses_counted() -> None:
    clock = FakeClock()
    pacer = Pacer(RATE_HZ, clock=clock, sleep=clock.sleep)
    costs = [0.1 * PERIOD_S] * 3000
    costs[1000] = 5.5 * PERIOD_S  # one tick stalls for 5.5 periods
    seen = _run(pacer, clock, 3000, costs)
    # the ticks due meanwhile run at once, without sleeping, each 0.1 period after the last
    assert seen[1001] - seen[1000] == pytest.approx(5.5 * PERIOD_S)
    assert seen[1002] - seen[1001] == pytest.approx(0.1 * PERIOD_S)
    s = pacer.stats()
    assert s.ticks == 3000  # none skipped
    # late by 4.5, 3.6, 2.7, 1.8 periods: four missed deadlines (0.9 late is not a miss)
    assert s.missed_deadlines == 4
    assert s.lateness_max_s == pytest.approx(4.5 * PERIOD_S)
    assert s.realtime_ratio == pytest.approx(1.0, abs=2e-3)
    assert not s.behind


def test_a_loop_slower_than_real_time_skips_ahead_and_is_behind() -> None:
    clock = FakeClock()
    pacer = Pacer(RATE_HZ, clock=clock, sleep=clock.sleep)
    _run(pacer, clock, 4000, cost_s=1.25 * PERIOD_S)  # each tick takes 1.25 periods
    s = pacer.stats()
    assert s.realtime_ratio == pytest.approx(0.8, abs=0.02)
    assert s.behind
    assert s.missed_deadlines > 900  # ticks skipped and late ticks, counted
    assert s.lateness_max_s <= (loop.MAX_CATCH_UP_TICKS + 2) * PERIOD_S
    assert s.lateness_p50_s > PERIOD_S


def test_behind_clears_only_once_the_loop_is_back_at_real_time() -> None:
    clock = FakeClock()
    pacer = Pacer(RATE_HZ, clock=clock, sleep=clock.sleep)
    _run(pacer, clock, 3000, cost_s=1.25 * PERIOD_S)
    assert pacer.stats().behind
    # back on time for a whole window: recovered
    pacer2_seen = _run(pacer, clock, 2500, cost_s=0.1 * PERIOD_S)
    assert len(pacer2_seen) == 2500
    s = pacer.stats()
    assert s.realtime_ratio > loop.RECOVERED_RATIO
    assert not s.behind


def test_a_stalled_loop_is_behind_and_its_overdue_tick_shows_as_lateness() -> None:
    """The node asks for the stats from its own thread: a loop stuck in a tick runs no ticks to
    count, and must not look healthy."""
    clock = FakeClock()
    pacer = Pacer(RATE_HZ, clock=clock, sleep=clock.sleep)
    _run(pacer, clock, 3000, cost_s=0.1 * PERIOD_S)
    clock.t += 0.25  # the next tick is a quarter second overdue
    s = pacer.stats()
    assert s.behind
    assert s.lateness_max_s >= 0.25 - PERIOD_S
    assert s.realtime_ratio < 0.9


def test_old_field_names_still_read() -> None:
    clock = FakeClock()
    pacer = Pacer(RATE_HZ, clock=clock, sleep=clock.sleep)
    _run(pacer, clock, 10, cost_s=[0.0] * 5 + [3.0 * PERIOD_S] + [0.0] * 4)
    s = pacer.stats()
    assert s.p99_lateness_s == s.lateness_p99_s
    assert s.max_lateness_s == s.lateness_max_s == pytest.approx(2.0 * PERIOD_S)


def test_stats_before_the_loop_runs() -> None:
    s = Pacer(RATE_HZ).stats()
    assert s.ticks == 0 and not s.behind and s.realtime_ratio == 1.0


def test_the_tick_is_handed_the_monotonic_clock() -> None:
    pacer = Pacer(500.0)
    stop = threading.Event()
    offsets: list[float] = []

    def tick(now: float) -> None:
        offsets.append(time.monotonic() - now)
        if len(offsets) == 50:
            stop.set()

    pacer.run(tick, stop)
    assert len(offsets) == 50
    assert all(0.0 <= d < 0.05 for d in offsets)


def test_rate_outside_its_range_is_refused_with_the_range() -> None:
    with pytest.raises(ValueError, match=r"outside \[1, 10000\] Hz"):
        Pacer(20_000.0)
