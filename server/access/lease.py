"""One control lease per robot: only its holder may command.

A lease taken through the API lapses after ``api_ttl_s`` without a command from its holder (a script
that died leaves it free); one taken from the browser lasts while the holder has a page open (and
``browser_grace_s`` after the last one closes, so a page reload keeps it). Taking a held lease needs
``takeover``; the previous holder is told. Pure: the clock is passed in.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

Via = Literal["api", "browser"]

API_TTL_S = 60.0
"""An API lease with no command this long lapses (long enough for a script's pauses)."""
BROWSER_GRACE_S = 5.0
"""A browser lease survives its last page this long (a reload)."""


@dataclass
class Lease:
    holder: str
    via: Via
    since: float
    last_active: float
    pages: int = 0
    """Open browser pages of the holder."""
    pages_closed_at: float | None = None


@dataclass(frozen=True)
class LeaseOutcome:
    ok: bool
    reason: str = ""
    previous: str | None = None
    """Whom the lease was taken from, on a takeover."""


class LeaseTable:
    def __init__(
        self,
        clock: Callable[[], float],
        api_ttl_s: float = API_TTL_S,
        browser_grace_s: float = BROWSER_GRACE_S,
    ) -> None:
        self.clock = clock
        self.api_ttl_s = api_ttl_s
        self.browser_grace_s = browser_grace_s
        self._leases: dict[str, Lease] = {}
        self._pages: dict[tuple[str, str], int] = {}
        self._lock = threading.RLock()
        """Re-entrant: a lapse calls on_change with it held, and on_change may read the table."""
        self.on_change: Callable[[str, str | None, str | None], None] | None = None
        """Called (robot, old holder, new holder) when a lease changes hands."""

    def _expire(self, robot: str, now: float) -> None:
        lease = self._leases.get(robot)
        if lease is None:
            return
        lapsed = False
        if lease.via == "api":
            lapsed = now - lease.last_active > self.api_ttl_s
        else:
            pages = self._pages.get((robot, lease.holder), 0)
            if pages == 0 and lease.pages_closed_at is not None:
                lapsed = now - lease.pages_closed_at > self.browser_grace_s
        if lapsed:
            del self._leases[robot]
            self._notify(robot, lease.holder, None)

    def _notify(self, robot: str, old: str | None, new: str | None) -> None:
        if self.on_change is not None and old != new:
            self.on_change(robot, old, new)

    def holder(self, robot: str) -> Lease | None:
        with self._lock:
            self._expire(robot, self.clock())
            lease = self._leases.get(robot)
            return None if lease is None else Lease(**vars(lease))

    def acquire(self, robot: str, who: str, via: Via, takeover: bool = False) -> LeaseOutcome:
        with self._lock:
            now = self.clock()
            self._expire(robot, now)
            cur = self._leases.get(robot)
            if cur is not None and cur.holder != who and not takeover:
                return LeaseOutcome(
                    False,
                    f"{cur.holder} holds control of {robot} (via {cur.via}); ask with takeover to take it",
                )
            previous = cur.holder if cur is not None and cur.holder != who else None
            since = cur.since if cur is not None and previous is None else now
            lease = Lease(who, via, since, now)
            if via == "browser" and self._pages.get((robot, who), 0) == 0:
                lease.pages_closed_at = now
            self._leases[robot] = lease
        self._notify(robot, None if cur is None else cur.holder, who)
        return LeaseOutcome(True, previous=previous)

    def release(self, robot: str, who: str) -> LeaseOutcome:
        with self._lock:
            self._expire(robot, self.clock())
            cur = self._leases.get(robot)
            if cur is None:
                return LeaseOutcome(True)
            if cur.holder != who:
                return LeaseOutcome(False, f"{cur.holder} holds control of {robot}, not {who}")
            del self._leases[robot]
        self._notify(robot, who, None)
        return LeaseOutcome(True)

    def end(self, robot: str) -> Lease | None:
        """End the robot's lease whoever holds it (the robot left the network): the lease that was."""
        with self._lock:
            cur = self._leases.pop(robot, None)
        if cur is not None:
            self._notify(robot, cur.holder, None)
        return cur

    def check(self, robot: str, who: str) -> LeaseOutcome:
        """May ``who`` command ``robot`` now? Renews the lease when it may."""
        with self._lock:
            now = self.clock()
            self._expire(robot, now)
            cur = self._leases.get(robot)
            if cur is None:
                return LeaseOutcome(False, f"no one holds control of {robot}: take the lease first")
            if cur.holder != who:
                return LeaseOutcome(False, f"{cur.holder} holds control of {robot}; take over to command it")
            cur.last_active = now
            return LeaseOutcome(True)

    def page_opened(self, robot: str, who: str) -> None:
        with self._lock:
            self._pages[(robot, who)] = self._pages.get((robot, who), 0) + 1
            cur = self._leases.get(robot)
            if cur is not None and cur.holder == who:
                cur.pages_closed_at = None

    def page_closed(self, robot: str, who: str) -> None:
        with self._lock:
            n = max(0, self._pages.get((robot, who), 0) - 1)
            self._pages[(robot, who)] = n
            cur = self._leases.get(robot)
            if n == 0 and cur is not None and cur.holder == who and cur.via == "browser":
                cur.pages_closed_at = self.clock()

    def tick(self) -> None:
        """Let lapsed leases go (called periodically, so that holders' commanders are dropped)."""
        with self._lock:
            now = self.clock()
            for robot in list(self._leases):
                self._expire(robot, now)
