"""The console's recordings: who may stop one (its owner or the lease holder), what monitors see of
it (its name, not the server's path), and its caps (size, duration, free space), each refused or
ended with its reason. The API through a real stack; the caps on a real Zenoh session in process."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from conftest import ROBOT, Stack
from pneuma.server.access.audit import AuditLog
from pneuma.server.access.limits import RECORDING
from pneuma.server.access.tokens import Identity, Role
from pneuma.server.recordings import RecordingRefusedError, Recordings

BASE = f"/api/robots/{ROBOT}"
ALICE = Identity("alice", Role.OPERATOR)


@pytest.fixture
def recorded(clean: Stack) -> Iterator[Stack]:
    """The clean stack; any recording left running is stopped by the lease holder afterwards."""
    yield clean
    st = clean.call("GET", f"{BASE}/recording", who="alice").body
    if st.get("recording"):
        clean.call("POST", f"{BASE}/lease", {"takeover": True}, who="alice")
        clean.call("DELETE", f"{BASE}/recording", who="alice")


def test_only_the_owner_or_the_lease_holder_stops_a_recording(recorded: Stack) -> None:
    s = recorded
    r = s.call("POST", f"{BASE}/recording", who="alice")
    assert r.status == 200, r.body
    assert r.body["recording"] and r.body["started_by"] == "alice"
    name = r.body["name"]
    assert name.endswith(".mcap") and r.body["path"].endswith(name)
    again = s.call("POST", f"{BASE}/recording", who="bob")
    assert again.status == 409 and "alice" in again.body["detail"]

    refused = s.call("DELETE", f"{BASE}/recording", who="bob")
    assert refused.status == 403, refused.body
    assert "alice started the recording" in refused.body["detail"], refused.body
    assert s.call("DELETE", f"{BASE}/recording", who="carol").status == 403, "a monitor"
    assert s.call("GET", f"{BASE}/recording", who="carol").body["recording"] is True, "still recording"

    assert s.call("POST", f"{BASE}/lease", who="bob").status == 200
    stopped = s.call("DELETE", f"{BASE}/recording", who="bob")
    assert stopped.status == 200, stopped.body
    assert stopped.body["recording"] is False and stopped.body["stopped_because"] == "stopped by bob"
    assert stopped.body["messages"] > 0 and stopped.body["bytes"] > 0
    audit = s.call("GET", "/api/audit?n=20", who="carol").body
    whats = [(e["who"], e["what"], e["ok"]) for e in audit if e["what"].startswith("record")]
    assert whats[-4:] == [
        ("bob", "record", False),
        ("bob", "record stop", False),
        ("carol", "record stop", False),
        ("bob", "record stop", True),
    ]


def test_monitors_see_the_recordings_name_not_where_the_server_keeps_it(recorded: Stack) -> None:
    s = recorded
    started = s.call("POST", f"{BASE}/recording", who="alice").body
    seen = s.call("GET", f"{BASE}/recording", who="carol").body
    assert seen["recording"] is True and seen["name"] == started["name"]
    assert seen["path"] is None
    assert str(s.home) not in json.dumps(seen)
    assert s.call("GET", f"{BASE}/recording", who="bob").body["path"] == started["path"], "an operator"
    s.call("DELETE", f"{BASE}/recording", who="alice")
    last = s.call("GET", f"{BASE}/recording", who="carol").body
    assert last["recording"] is False and last["name"] == started["name"] and last["path"] is None
    assert last["stopped_because"] == "stopped by alice"


# ------------------------------------------------------------------------------------- caps
class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture
def session() -> Iterator[zenoh.Session]:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", f'["tcp/127.0.0.1:{_free_port()}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(conf)
    try:
        yield s
    finally:
        s.close()


def desk(session: zenoh.Session, tmp_path: Path, clock: Clock, **limits: float) -> Recordings:
    return Recordings(
        session, tmp_path, AuditLog(tmp_path / "audit.jsonl"), clock, dataclasses.replace(RECORDING, **limits)
    )


def test_a_recording_past_its_duration_cap_is_stopped_with_the_reason(
    session: zenoh.Session, tmp_path: Path
) -> None:
    clock = Clock()
    d = desk(session, tmp_path, clock, max_duration_s=60.0)
    d.start(ALICE, "capbot", "api")
    clock.t += 59.0
    d.enforce()
    assert d.status("capbot").recording, "under the cap"
    clock.t += 1.0
    d.enforce()
    st = d.status("capbot", ALICE)
    assert not st.recording and st.stopped_because == "duration cap reached (60 s)"
    assert st.path is not None and Path(st.path).is_file()
    entry = json.loads((tmp_path / "audit.jsonl").read_text().splitlines()[-1])
    assert (entry["who"], entry["what"], entry["via"]) == ("console", "record stop", "console")


def test_a_recording_past_its_size_cap_is_stopped_with_the_reason(
    session: zenoh.Session, tmp_path: Path
) -> None:
    cap = 100_000
    d = desk(session, tmp_path, Clock(), max_bytes=cap)
    d.start(ALICE, "capbot", "api")
    pub = session.declare_publisher("pneuma/capbot/pressures")
    payload = json.dumps({"junk": "x" * 1000})
    deadline = time.monotonic() + 20.0
    try:
        while (d.status("capbot").bytes or 0) < cap:  # the writer flushes 256 KiB chunks
            assert time.monotonic() < deadline, d.status("capbot")
            for _ in range(50):
                pub.put(payload)
            time.sleep(0.01)
            assert d.status("capbot").recording
        d.enforce()
    finally:
        with contextlib.suppress(zenoh.ZError):
            pub.undeclare()
    st = d.status("capbot")
    assert not st.recording
    assert st.stopped_because is not None and st.stopped_because.startswith("size cap reached (")
    assert f"of {cap} bytes" in st.stopped_because


def test_a_recording_without_the_free_space_for_its_cap_is_refused(
    session: zenoh.Session, tmp_path: Path
) -> None:
    d = desk(session, tmp_path, Clock(), min_free_bytes=10**18)
    with pytest.raises(RecordingRefusedError) as exc:
        d.start(ALICE, "capbot", "api")
    assert exc.value.kind == "storage"
    assert "GB free for recordings; a recording needs 1000000000.0 GB" in exc.value.detail
    assert not list(tmp_path.glob("*.mcap")), "nothing was started"
    assert not d.status("capbot").recording
