"""Latency in view (issue 16, item 3): input-to-applied and robot-to-scene, p50 and p99 over 10 s.

*Input-to-applied*: a page stamps each nudge or rate post with ``made_ms`` (its wall clock); the
console checks it (:func:`made_ns_from_ms`), streams it with the target it makes (``made_ns`` on
``pivot/servo_jp``), and the robot times each new one to when it took it for its next tick, publishing
the window on ``timing`` (``servo_latency``). *Robot-to-scene*: the scene times each frame it draws by
the stamp of the tool pose it drew, mapped to wall-clock time by the robot's ``timing`` (its stamp and
``wall_ns`` together). Both compare wall clocks: exact on one host, off by the clocks' offset across
hosts (docs/console.md, "Latency").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import viser
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.client.link import RobotLink
from pneuma.robot.node.latency import WARN_S, LatencyWindow
from pneuma.server.fixed_text import FixedText, escape

MADE_AHEAD_MAX_S = 0.5
"""How far ahead of the console's clock ``made_ms`` may be: the skew of NTP-kept clocks, with margin."""
MADE_AGE_MAX_S = 5.0
"""How old ``made_ms`` may be: an input older than this is stale (or its clock is wrong)."""
LINE_PERIOD_S = 0.5
"""The panel's latency line changes at most twice a second."""


def made_ns_from_ms(made_ms: float | None, now_ns: int | None = None) -> int | None:
    """``made_ms`` (wall clock, ms since the epoch) as ns; ValueError saying what is valid if it is
    not finite or not within [now - MADE_AGE_MAX_S, now + MADE_AHEAD_MAX_S] of the console's clock."""
    if made_ms is None:
        return None
    now_ns = time.time_ns() if now_ns is None else now_ns
    now_ms = now_ns * 1e-6
    if not math.isfinite(made_ms):
        raise ValueError(f"made_ms {made_ms} is not a finite number of ms since the Unix epoch")
    ahead_ms = made_ms - now_ms
    if ahead_ms > MADE_AHEAD_MAX_S * 1e3 or ahead_ms < -MADE_AGE_MAX_S * 1e3:
        where = f"{ahead_ms:+.0f} ms from the console's clock ({now_ms:.0f})"
        raise ValueError(
            f"made_ms {made_ms:.0f} is {where}: valid is from {MADE_AGE_MAX_S:g} s before to "
            f"{MADE_AHEAD_MAX_S:g} s after it (wall clock, ms since the Unix epoch; is this host's "
            "clock set?)"
        )
    return round(made_ms * 1e6)


def observe_drawn(link: RobotLink, drawn: P.Published | None, window: LatencyWindow) -> None:
    """The age of ``drawn`` (a message the scene has just drawn) by the robot's wall clock, into
    ``window``; nothing when the robot has not said how its stamps map to wall-clock time."""
    timing = link.latest(P.TIMING, P.Timing)
    if drawn is None or timing is None or timing.wall_ns is None:
        return
    if link.info is not None and link.info.io == "replay":
        return  # recorded stamps: their age is the recording's
    offset_s = timing.wall_ns * 1e-9 - timing.stamp
    window.add(time.monotonic(), time.time() - (drawn.stamp + offset_s))


def latencies(
    link: RobotLink, drawn: LatencyWindow | None
) -> tuple[P.LatencyStats | None, P.LatencyStats | None, str]:
    """(input-to-applied, robot-to-scene, the warning past :data:`WARN_S` or '')."""
    timing = link.latest(P.TIMING, P.Timing)
    applied = None if timing is None else timing.servo_latency
    scene = None if drawn is None else drawn.stats(time.monotonic())
    late = [
        f"{what} p99 {s.p99_s * 1e3:.0f} ms"
        for what, s in (("input-to-applied", applied), ("robot-to-scene", scene))
        if s is not None and s.p99_s > WARN_S
    ]
    warning = f"{' and '.join(late)}: past {WARN_S * 1e3:.0f} ms" if late else ""
    return applied, scene, warning


def _fmt(s: P.LatencyStats | None) -> str:
    return "no samples in 10 s" if s is None else f"p50 {s.p50_s * 1e3:.1f} ms, p99 {s.p99_s * 1e3:.1f} ms"


class LatencyLine:
    """The panel's latency block: three lines high, changed at most every :data:`LINE_PERIOD_S` and
    only when its text does; a notification once each time a latency goes past :data:`WARN_S`."""

    def __init__(
        self,
        client: viser.ClientHandle,
        link: RobotLink,
        drawn: LatencyWindow | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.text = FixedText(client.gui, 3)
        self.client = client
        self.link = link
        self.drawn = drawn
        self.clock = clock
        self._next_s = -1.0
        self._warned = False
        self.text.set("input-to-applied: no samples in 10 s", "robot-to-scene: no samples in 10 s")

    def refresh(self) -> None:
        now = self.clock()
        if now < self._next_s:
            return
        self._next_s = now + LINE_PERIOD_S
        applied, scene, warning = latencies(self.link, self.drawn)
        alert = f'<b style="color:#b00">{escape(warning)}</b>' if warning else ""
        self.text.set(f"input-to-applied: {_fmt(applied)}", f"robot-to-scene: {_fmt(scene)}", alert)
        if warning and not self._warned:
            self.client.add_notification(
                title="latency", body=warning, color="orange", auto_close_seconds=8.0
            )
        self._warned = bool(warning)
