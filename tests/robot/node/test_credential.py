"""The commander credential's file (issued 0600, refused when others may read it) and the
authenticator's checks (robot/node/auth.py): a valid message is taken once; a replay, another key,
an altered payload, key or name, a missing or malformed attachment are refused with their reason."""

from __future__ import annotations

import json
import os
import stat
import threading
import time
from pathlib import Path

import pytest
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.node import credential as C  # noqa: N812
from pneuma.robot.node.auth import CredentialRing, Signer, Verifier

KEY = "pneuma/arm1/cmd/enable"


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_issued_credential_is_its_users_alone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """pneuma robot's default: PNEUMA_HOME/robots/<id>/commander.key, mode 0600 in directories of
    mode 0700 (whatever the umask), a 32-byte random key; issued once, then read again as it is."""
    monkeypatch.setenv("PNEUMA_HOME", str(tmp_path / "home"))
    old = os.umask(0o022)
    try:
        cred, issued = C.load_or_issue("arm1")
    finally:
        os.umask(old)
    assert issued and cred.path == tmp_path / "home" / "robots" / "arm1" / "commander.key"
    assert _mode(cred.path) == 0o600
    assert _mode(cred.path.parent) == 0o700 and _mode(cred.path.parent.parent) == 0o700
    assert len(cred.key) == C.KEY_BYTES
    again, issued = C.load_or_issue("arm1")
    assert not issued and again.key == cred.key
    other = C.issue(tmp_path / "other.key", "arm1")
    assert other.key != cred.key  # random
    assert cred.key.hex() not in repr(cred)  # never printed by accident


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o660, 0o602])
def test_a_credential_others_may_read_or_write_is_refused(tmp_path: Path, mode: int) -> None:
    """Group or world readable (or writable): refused, naming the mode and the chmod that fixes it."""
    cred = C.issue(tmp_path / "commander.key", "arm1")
    assert cred.path is not None
    os.chmod(cred.path, mode)
    with pytest.raises(C.CredentialError) as err:
        C.load(cred.path, "arm1")
    assert f"{mode:04o}" in str(err.value) and f"chmod 600 {cred.path}" in str(err.value)
    with pytest.raises(C.CredentialError):
        C.load_or_issue("arm1", cred.path)  # as pneuma robot --credential FILE does
    os.chmod(cred.path, 0o600)
    assert C.load(cred.path, "arm1").key == cred.key


def test_a_wrong_missing_or_malformed_credential_is_refused(tmp_path: Path) -> None:
    cred = C.issue(tmp_path / "commander.key", "arm1")
    assert cred.path is not None
    with pytest.raises(C.CredentialError, match="robot arm1's, not robot arm2's"):
        C.load(cred.path, "arm2")
    with pytest.raises(C.CredentialError, match="no such file"):
        C.load(tmp_path / "none.key")
    bad = tmp_path / "bad.key"
    bad.write_text(json.dumps({"format": C.FORMAT, "version": 1, "robot_id": "arm1", "key": "c2hvcnQ"}))
    os.chmod(bad, 0o600)
    with pytest.raises(C.CredentialError, match="5-byte key"):
        C.load(bad)
    bad.write_text("not json")
    with pytest.raises(C.CredentialError, match="malformed"):
        C.load(bad)


def test_two_processes_issuing_at_once_get_one_key(tmp_path: Path) -> None:
    """Several issuers racing for one file: every one ends with the same key (the file's)."""
    path = tmp_path / "robots" / "arm1" / "commander.key"
    keys: list[bytes] = []
    threads = [threading.Thread(target=lambda: keys.append(C.issue(path, "arm1").key)) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(keys)) == 1 and C.load(path).key == keys[0]
    assert [p.name for p in path.parent.iterdir()] == ["commander.key"]  # no temporary left


def _signed(signer: Signer, payload: bytes = b"{}", key: str = KEY) -> bytes:
    return signer.attachment(key, payload)


def test_a_signed_message_is_taken_once_and_its_replay_refused(tmp_path: Path) -> None:
    cred = C.issue(tmp_path / "c.key", "arm1")
    signer = Signer(cred, "console:alice")
    v = Verifier(cred.key)
    att = _signed(signer)
    ok = v.check("cmd", KEY, b"{}", att)
    assert ok.ok and ok.sender == "console:alice"
    again = v.check("cmd", KEY, b"{}", att)
    assert not again.ok and again.failure == P.AuthFailure.REPLAYED and "already used" in again.reason
    # the same counter is independent on the servo channel (another ordering on the network)
    assert v.check("servo", KEY, b"{}", att).ok


def test_tampered_or_foreign_messages_are_refused(tmp_path: Path) -> None:
    cred = C.issue(tmp_path / "c.key", "arm1")
    v = Verifier(cred.key)
    signer = Signer(cred, "console:alice")
    att = _signed(signer, b'{"mode": "hold"}')
    for key, payload, attachment in [
        (KEY, b'{"mode": "pivot"}', att),  # payload altered
        ("pneuma/arm2/cmd/enable", b'{"mode": "hold"}', att),  # moved to another key
        (KEY, b'{"mode": "hold"}', att.replace(b"console:alice", b"console:mallo")),  # name altered
    ]:
        r = v.check("cmd", key, payload, attachment)
        assert not r.ok and r.failure == P.AuthFailure.BAD_MAC, r
    stranger = Signer(C.issue(tmp_path / "other.key", "arm1"), "console:alice")
    r = v.check("cmd", KEY, b"{}", _signed(stranger))
    assert not r.ok and r.failure == P.AuthFailure.BAD_MAC and "credential" in r.reason
    r = v.check("cmd", KEY, b"{}", None)
    assert not r.ok and r.failure == P.AuthFailure.MISSING
    for junk in (b"console:alice", b'{"v": 1}', b"x" * 1000, b'{"v": 2, "sender": "a", "counter": 1}'):
        r = v.check("cmd", KEY, b"{}", junk)
        assert not r.ok and r.failure == P.AuthFailure.MALFORMED, (junk, r)


def test_counters_before_the_robot_started_or_out_of_the_window_are_refused(tmp_path: Path) -> None:
    """A message signed before the robot started (captured in an earlier run) is refused; one that
    overtook another within the replay window is taken; one older than the window is refused."""
    cred = C.issue(tmp_path / "c.key", "arm1")
    early = Signer(cred, "script:lab")
    captured = _signed(early)  # signed before this robot started
    time.sleep(0.01)
    v = Verifier(cred.key)
    r = v.check("cmd", KEY, b"{}", captured)
    assert not r.ok and r.failure == P.AuthFailure.REPLAYED and "before the robot started" in r.reason
    signer = Signer(cred, "script:lab")
    first, second = _signed(signer), _signed(signer)
    assert v.check("cmd", KEY, b"{}", second).ok
    assert v.check("cmd", KEY, b"{}", first).ok  # arrived second: within the window, never seen
    narrow = Verifier(cred.key, window_ns=1_000_000)  # a 1 ms window
    a = _signed(signer)
    time.sleep(0.01)
    assert narrow.check("cmd", KEY, b"{}", _signed(signer)).ok
    r = narrow.check("cmd", KEY, b"{}", a)
    assert not r.ok and r.failure == P.AuthFailure.REPLAYED and "older than the newest" in r.reason


def test_the_console_finds_a_credential_issued_after_it_started(tmp_path: Path) -> None:
    ring = CredentialRing(home=tmp_path)
    ring.RECHECK_S = 0.0
    cred, why = ring.get("arm1")
    assert cred is None and "no commander credential for robot arm1" in why
    issued = C.issue(C.default_path("arm1", tmp_path), "arm1")
    cred, why = ring.get("arm1")
    assert cred is not None and cred.key == issued.key and why == ""
    given = C.issue(tmp_path / "elsewhere.key", "arm2")
    assert given.path is not None
    ring2 = CredentialRing([given.path], home=tmp_path)
    found, _ = ring2.get("arm2")
    assert found is not None and found.key == given.key
    os.chmod(given.path, 0o644)
    with pytest.raises(C.CredentialError, match="chmod 600"):
        CredentialRing([given.path], home=tmp_path)  # a console given an unsafe file refuses to start
