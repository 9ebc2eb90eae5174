"""Unit tests of the control lease (server/access/lease.py), on an injected clock: one holder per
robot, takeover, the API lease's time-to-live, the browser lease's pages and grace, and on_change."""

from __future__ import annotations

import threading

import pytest
from pneuma.server.access.lease import LeaseTable

R = "arm1"
TTL = 60.0
GRACE = 5.0


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def changes() -> list[tuple[str, str | None, str | None]]:
    return []


@pytest.fixture
def table(clock: Clock, changes: list[tuple[str, str | None, str | None]]) -> LeaseTable:
    t = LeaseTable(clock, api_ttl_s=TTL, browser_grace_s=GRACE)
    t.on_change = lambda robot, old, new: changes.append((robot, old, new))
    return t


def holder(table: LeaseTable, robot: str = R) -> str | None:
    lease = table.holder(robot)
    return None if lease is None else lease.holder


# ------------------------------------------------------------------------------------- holder
def test_a_free_lease_is_taken_and_its_holder_may_command(table: LeaseTable, clock: Clock) -> None:
    assert holder(table) is None
    out = table.acquire(R, "alice", "api")
    assert out.ok and out.previous is None
    lease = table.holder(R)
    assert lease is not None
    assert (lease.holder, lease.via, lease.since) == ("alice", "api", clock.t)
    assert table.check(R, "alice").ok


def test_without_the_lease_a_command_is_refused_with_the_reason(table: LeaseTable) -> None:
    free = table.check(R, "alice")
    assert not free.ok and "take the lease first" in free.reason
    table.acquire(R, "bob", "api")
    other = table.check(R, "alice")
    assert not other.ok and "bob" in other.reason


def test_leases_are_per_robot(table: LeaseTable) -> None:
    table.acquire("arm1", "alice", "api")
    assert table.acquire("arm2", "bob", "api").ok
    assert holder(table, "arm1") == "alice" and holder(table, "arm2") == "bob"
    assert not table.check("arm2", "alice").ok


def test_the_holder_taking_it_again_keeps_its_since(table: LeaseTable, clock: Clock) -> None:
    table.acquire(R, "alice", "api")
    first = table.holder(R)
    clock.advance(10)
    out = table.acquire(R, "alice", "api")
    assert out.ok and out.previous is None
    again = table.holder(R)
    assert first is not None and again is not None and again.since == first.since


def test_holder_returns_a_copy_not_the_live_lease(table: LeaseTable) -> None:
    table.acquire(R, "alice", "api")
    copy = table.holder(R)
    assert copy is not None
    copy.holder = "mallory"
    assert holder(table) == "alice"


# ----------------------------------------------------------------------------------- takeover
def test_a_held_lease_is_refused_without_takeover_naming_the_holder(table: LeaseTable) -> None:
    table.acquire(R, "alice", "browser")
    out = table.acquire(R, "bob", "api")
    assert not out.ok
    assert "alice" in out.reason and "takeover" in out.reason and "browser" in out.reason
    assert holder(table) == "alice"


def test_takeover_moves_the_lease_and_names_the_previous_holder(table: LeaseTable, clock: Clock) -> None:
    table.acquire(R, "alice", "api")
    clock.advance(3)
    out = table.acquire(R, "bob", "api", takeover=True)
    assert out.ok and out.previous == "alice"
    lease = table.holder(R)
    assert lease is not None and lease.holder == "bob" and lease.since == clock.t
    assert not table.check(R, "alice").ok
    assert table.check(R, "bob").ok


def test_takeover_of_a_free_lease_is_a_plain_take(table: LeaseTable) -> None:
    out = table.acquire(R, "bob", "api", takeover=True)
    assert out.ok and out.previous is None and holder(table) == "bob"


# ------------------------------------------------------------------------------------ release
def test_release_by_the_holder_frees_it(table: LeaseTable) -> None:
    table.acquire(R, "alice", "api")
    assert table.release(R, "alice").ok
    assert holder(table) is None


def test_release_by_someone_else_is_refused_and_keeps_the_holder(table: LeaseTable) -> None:
    table.acquire(R, "alice", "api")
    out = table.release(R, "bob")
    assert not out.ok and "alice" in out.reason and "bob" in out.reason
    assert holder(table) == "alice"


def test_releasing_a_free_lease_is_harmless(table: LeaseTable) -> None:
    assert table.release(R, "alice").ok
    assert holder(table) is None


# ---------------------------------------------------------------------------------- API lease
def test_an_api_lease_lapses_after_its_ttl_without_a_command(table: LeaseTable, clock: Clock) -> None:
    table.acquire(R, "alice", "api")
    clock.advance(TTL - 0.1)
    assert holder(table) == "alice"
    clock.advance(0.2)
    assert holder(table) is None
    assert not table.check(R, "alice").ok
    assert table.acquire(R, "bob", "api").ok, "a lapsed lease is free for anyone"


def test_each_command_renews_an_api_lease(table: LeaseTable, clock: Clock) -> None:
    table.acquire(R, "alice", "api")
    for _ in range(5):
        clock.advance(TTL * 0.9)
        assert table.check(R, "alice").ok
    assert holder(table) == "alice"
    clock.advance(TTL + 0.1)
    assert holder(table) is None


def test_a_refused_check_does_not_renew_someone_elses_lease(table: LeaseTable, clock: Clock) -> None:
    table.acquire(R, "alice", "api")
    clock.advance(TTL * 0.9)
    assert not table.check(R, "bob").ok
    clock.advance(TTL * 0.2)
    assert holder(table) is None


def test_tick_lets_a_lapsed_lease_go_and_tells_on_change(
    table: LeaseTable, clock: Clock, changes: list[tuple[str, str | None, str | None]]
) -> None:
    table.acquire(R, "alice", "api")
    table.acquire("arm2", "bob", "api")
    changes.clear()
    clock.advance(TTL / 2)
    table.check("arm2", "bob")
    clock.advance(TTL / 2 + 1)
    table.tick()
    assert changes == [(R, "alice", None)]
    table.tick()
    assert changes == [(R, "alice", None)], "told once"


# ------------------------------------------------------------------------------ browser lease
def test_a_browser_lease_lasts_while_a_page_is_open(table: LeaseTable, clock: Clock) -> None:
    table.page_opened(R, "alice")
    table.acquire(R, "alice", "browser")
    clock.advance(TTL * 10)  # far beyond both the API ttl and the grace
    table.tick()
    assert holder(table) == "alice"


def test_a_browser_lease_lapses_after_the_grace_once_the_last_page_closes(
    table: LeaseTable, clock: Clock, changes: list[tuple[str, str | None, str | None]]
) -> None:
    table.page_opened(R, "alice")
    table.page_opened(R, "alice")
    table.acquire(R, "alice", "browser")
    clock.advance(100)
    table.page_closed(R, "alice")
    clock.advance(GRACE * 10)
    assert holder(table) == "alice", "one page is still open"
    table.page_closed(R, "alice")
    clock.advance(GRACE - 0.1)
    assert holder(table) == "alice", "within the grace"
    changes.clear()
    clock.advance(0.2)
    table.tick()
    assert holder(table) is None
    assert changes == [(R, "alice", None)]


def test_a_page_reload_within_the_grace_keeps_a_browser_lease(table: LeaseTable, clock: Clock) -> None:
    table.page_opened(R, "alice")
    table.acquire(R, "alice", "browser")
    table.page_closed(R, "alice")
    clock.advance(GRACE * 0.5)
    table.page_opened(R, "alice")
    clock.advance(GRACE * 100)
    assert holder(table) == "alice"


def test_a_browser_lease_taken_with_no_page_open_lapses_after_the_grace(
    table: LeaseTable, clock: Clock
) -> None:
    table.acquire(R, "alice", "browser")
    clock.advance(GRACE - 0.1)
    assert holder(table) == "alice"
    clock.advance(0.2)
    assert holder(table) is None


def test_someone_elses_pages_do_not_keep_a_browser_lease(table: LeaseTable, clock: Clock) -> None:
    table.page_opened(R, "bob")
    table.page_opened(R, "alice")
    table.acquire(R, "alice", "browser")
    table.page_closed(R, "alice")
    clock.advance(GRACE + 0.1)
    assert holder(table) is None


def test_closing_more_pages_than_were_opened_does_not_go_negative(table: LeaseTable, clock: Clock) -> None:
    table.page_closed(R, "alice")
    table.page_closed(R, "alice")
    table.page_opened(R, "alice")
    table.acquire(R, "alice", "browser")
    clock.advance(GRACE * 10)
    assert holder(table) == "alice", "the one page opened is open"


# ---------------------------------------------------------------------------------- on_change
def test_on_change_is_told_robot_old_and_new_holder(
    table: LeaseTable, changes: list[tuple[str, str | None, str | None]]
) -> None:
    table.acquire(R, "alice", "api")
    table.acquire(R, "alice", "api")  # same holder: no change
    table.acquire(R, "bob", "api")  # refused: no change
    table.acquire(R, "bob", "api", takeover=True)
    table.release(R, "alice")  # refused: no change
    table.release(R, "bob")
    table.release(R, "bob")  # already free: no change
    assert changes == [(R, None, "alice"), (R, "alice", "bob"), (R, "bob", None)]


def test_on_change_may_read_the_table_when_a_lease_lapses(table: LeaseTable, clock: Clock) -> None:
    """A listener that asks who holds the lease (to show it, as the console's pages do) must not
    deadlock the table, whether the change came from a take or from a lapse."""
    seen: list[str | None] = []
    table.on_change = lambda robot, old, new: seen.append(holder(table, robot))
    table.acquire(R, "alice", "api")
    clock.advance(TTL + 1)
    worker = threading.Thread(target=table.tick, daemon=True)
    worker.start()
    worker.join(timeout=5)
    assert not worker.is_alive(), "tick() deadlocked: on_change was called with the table's lock held"
    assert seen == ["alice", None]


def test_a_robot_leaving_the_network_ends_its_lease_and_it_must_be_taken_anew(
    table: LeaseTable, changes: list[tuple[str, str | None, str | None]]
) -> None:
    table.acquire(R, "alice", "browser")
    table.acquire("arm2", "bob", "api")
    ended = table.end(R)
    assert ended is not None and (ended.holder, ended.via) == ("alice", "browser")
    assert holder(table) is None and holder(table, "arm2") == "bob"
    assert changes[-1] == (R, "alice", None)
    assert not table.check(R, "alice").ok  # back on the network, alice must take it again
    assert table.end(R) is None and changes[-1] == (R, "alice", None)  # nothing held: nothing told
