"""Unit tests of the audit log (server/access/audit.py): one JSON line per entry, appended, and its tail."""

from __future__ import annotations

import json
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import pytest
from pneuma.server.access.audit import AuditLog


@pytest.fixture
def log(tmp_path: Path) -> AuditLog:
    return AuditLog(tmp_path / "audit.jsonl")


def parse_time(stamp: str) -> float:
    return datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=UTC).timestamp()


def lines(log: AuditLog) -> list[dict[str, object]]:
    return [json.loads(x) for x in log.path.read_text().splitlines()]


def test_each_entry_is_one_json_line_with_time_who_what_and_result(log: AuditLog) -> None:
    before = time.time()
    log.append("alice", "arm1", "enable", True, via="api")
    log.append(
        "bob", "arm1", "mode", False, "mode changes need ENABLED", payload={"mode": "pivot"}, via="browser"
    )
    after = time.time()
    raw = log.path.read_text()
    assert raw.endswith("\n") and raw.count("\n") == 2
    first, second = lines(log)
    assert first["who"] == "alice" and first["what"] == "enable" and first["robot"] == "arm1"
    assert first["ok"] is True and first["result"] == "ok" and first["via"] == "api"
    assert first["payload"] is None
    assert second["who"] == "bob" and second["what"] == "mode" and second["ok"] is False
    assert second["result"] == "mode changes need ENABLED", "a refusal's result is its reason"
    assert second["payload"] == {"mode": "pivot"} and second["via"] == "browser"
    for entry in (first, second):
        assert isinstance(entry["time"], str)
        assert before - 0.002 <= parse_time(entry["time"]) <= after + 0.002


def test_a_success_keeps_its_detail(log: AuditLog) -> None:
    log.append("bob", "arm1", "lease takeover", True, "taken from alice", via="api")
    entry = lines(log)[0]
    assert entry["ok"] is True and entry["result"] == "ok"
    assert entry["detail"] == "taken from alice", "a takeover's entry says from whom"


def test_append_keeps_what_was_there(log: AuditLog) -> None:
    log.path.write_text('{"who":"earlier","what":"enable","ok":true,"result":"ok"}\n')
    AuditLog(log.path).append("alice", "arm1", "disable", True)
    assert [e["who"] for e in lines(log)] == ["earlier", "alice"]


def test_the_time_is_the_instant_of_the_append_to_the_millisecond(
    log: AuditLog, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Seconds and milliseconds come from one reading of the clock: read twice across the turn of a
    second, they would mix the two (an entry a second early, out of order with its neighbours)."""
    turn = 1_800_000_000.0
    readings = iter(turn - 0.0004 + 0.0003 * i for i in range(100))  # a clock that ticks per reading
    real_gmtime = time.gmtime

    def clock() -> float:
        return next(readings)

    monkeypatch.setattr(time, "time", clock)
    monkeypatch.setattr(time, "gmtime", lambda secs=None: real_gmtime(clock() if secs is None else secs))
    t0 = clock()
    log.append("alice", "arm1", "estop", True)
    t1 = clock()
    monkeypatch.undo()
    stamp = parse_time(str(lines(log)[0]["time"]))
    assert t0 - 0.001 <= stamp <= t1, f"logged {stamp:.4f}, appended within [{t0:.4f}, {t1:.4f}]"


def test_payloads_that_are_not_json_are_logged_as_text(log: AuditLog) -> None:
    log.append("alice", "arm1", "pivot", True, payload={"at": Path("/x"), "v": (1.0, 2.0)})
    entry = lines(log)[0]
    assert entry["payload"] == {"at": "/x", "v": [1.0, 2.0]}


def test_a_multiline_reason_stays_on_one_line(log: AuditLog) -> None:
    log.append("alice", "arm1", "enable", False, "first line\nsecond line")
    assert log.path.read_text().count("\n") == 1
    assert lines(log)[0]["result"] == "first line\nsecond line"


def test_tail_returns_the_last_entries_oldest_first(log: AuditLog) -> None:
    for i in range(10):
        log.append("alice", "arm1", f"cmd{i}", True)
    assert [e["what"] for e in log.tail(3)] == ["cmd7", "cmd8", "cmd9"]
    assert len(log.tail(50)) == 10
    assert log.tail(1)[0]["what"] == "cmd9"


def test_tail_of_a_log_not_yet_written_is_empty(log: AuditLog) -> None:
    assert log.tail() == []
    assert not log.path.exists()


def test_tail_skips_a_torn_last_line(log: AuditLog) -> None:
    """A crash mid-write leaves a partial line: the log must still be readable (GET /api/audit)."""
    log.append("alice", "arm1", "enable", True)
    with log.path.open("a") as f:
        f.write('{"time":"2026-01-01T00:00:00.000Z","who":"bo')
    log.append("bob", "arm1", "disable", True)
    assert [e["who"] for e in log.tail(10)] == ["alice", "bob"]


def test_concurrent_appends_each_land_as_a_whole_line(log: AuditLog) -> None:
    def worker(who: str) -> None:
        for i in range(50):
            log.append(who, "arm1", "grip", True, payload={"closure": i / 50, "pad": "x" * 500})

    threads = [threading.Thread(target=worker, args=(f"op{k}",)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    entries = lines(log)
    assert len(entries) == 400
    for k in range(8):
        mine = [e["payload"]["closure"] for e in entries if e["who"] == f"op{k}"]  # type: ignore[index]
        assert mine == [i / 50 for i in range(50)], "each writer's entries are whole and in order"
