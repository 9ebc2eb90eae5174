"""Unit tests of the token store (server/access/tokens.py): hashed at rest, 0600, constant-time
verification, revocation, re-reading on change, and clear refusals of bad roles and names."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path

import pytest
from pneuma.robot.errors import ParameterError
from pneuma.server.access import tokens as tokens_mod
from pneuma.server.access.tokens import Identity, Role, TokenStore


@pytest.fixture
def path(tmp_path: Path) -> Path:
    return tmp_path / "tokens.json"


def test_token_is_stored_only_as_its_sha256(path: Path) -> None:
    store = TokenStore(path)
    token = store.create("operator", "alice")
    text = path.read_text()
    assert token not in text
    secret = token.split("_", 2)[2]
    assert secret not in text, "the random part of the token must not be stored either"
    entries = json.loads(text)["tokens"]
    assert [e["name"] for e in entries] == ["alice"]
    assert entries[0]["sha256"] == hashlib.sha256(token.encode()).hexdigest()
    assert entries[0]["role"] == "operator"


def test_token_format_names_the_role_and_carries_256_random_bits(path: Path) -> None:
    store = TokenStore(path)
    op = store.create(Role.OPERATOR, "alice")
    mon = store.create(Role.MONITOR, "carol")
    assert op.startswith("pn_o_") and mon.startswith("pn_m_")
    assert len(op.split("_", 2)[2]) >= 43  # token_urlsafe(32): 256 bits
    assert op != store.create(Role.OPERATOR, "alice"), "a new token each time"


def test_store_file_is_private_mode_0600(path: Path) -> None:
    old = os.umask(0)
    try:
        TokenStore(path).create("operator", "alice")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600


def test_store_stays_0600_when_a_stale_temporary_file_is_world_readable(path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text("left over by a crashed writer")
    tmp.chmod(0o644)
    TokenStore(path).create("operator", "alice")
    mode = stat.S_IMODE(path.stat().st_mode)
    assert mode == 0o600, f"tokens.json is {oct(mode)} after a save over a 0644 leftover"


def test_verify_returns_the_identity_of_a_valid_token(path: Path) -> None:
    store = TokenStore(path)
    alice = store.create("operator", "alice")
    carol = store.create("monitor", "carol")
    assert store.verify(alice) == Identity("alice", Role.OPERATOR)
    assert store.verify(carol) == Identity("carol", Role.MONITOR)
    op, mon = store.verify(alice), store.verify(carol)
    assert op is not None and op.can_command
    assert mon is not None and not mon.can_command


@pytest.mark.parametrize("bad", [None, "", "pn_o_wrong", "x" * 10_000, "pn_o_\u00e9\u00e8"])
def test_verify_returns_none_for_a_missing_or_unknown_token(path: Path, bad: str | None) -> None:
    store = TokenStore(path)
    good = store.create("operator", "alice")
    assert store.verify(bad) is None
    assert store.verify(good[:-1]) is None, "a prefix of a valid token is not valid"


def test_verify_with_no_store_file_knows_no_one(path: Path) -> None:
    assert TokenStore(path).verify("pn_o_anything") is None
    assert not path.exists()


@pytest.mark.parametrize("which", ["first", "last", "none"])
def test_verify_compares_every_entry_in_constant_time(
    path: Path, monkeypatch: pytest.MonkeyPatch, which: str
) -> None:
    store = TokenStore(path)
    toks = [store.create("operator", f"op{i}") for i in range(5)]
    calls: list[tuple[str, str]] = []
    real = tokens_mod.hmac.compare_digest

    def spy(a: str, b: str) -> bool:
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(tokens_mod.hmac, "compare_digest", spy)
    token = {"first": toks[0], "last": toks[-1], "none": "pn_o_nobody"}[which]
    ident = store.verify(token)
    assert (ident is None) == (which == "none")
    assert len(calls) == len(toks), "the number of comparisons must not depend on where (or if) it matches"
    assert all(a == hashlib.sha256(token.encode()).hexdigest() for a, _ in calls), "digests are compared"


def test_revoke_stops_a_token_working(path: Path) -> None:
    store = TokenStore(path)
    alice = store.create("operator", "alice")
    bob = store.create("operator", "bob")
    assert store.revoke("alice") is True
    assert store.verify(alice) is None
    assert store.verify(bob) == Identity("bob", Role.OPERATOR)
    assert [e["name"] for e in store.list()] == ["bob"]
    assert store.revoke("alice") is False, "revoking an unknown name reports that nothing was revoked"


def test_list_shows_names_and_roles_but_no_hashes(path: Path) -> None:
    store = TokenStore(path)
    store.create("operator", "alice")
    store.create("monitor", "carol")
    listed = store.list()
    assert {(e["name"], e["role"]) for e in listed} == {("alice", "operator"), ("carol", "monitor")}
    assert all("sha256" not in e and "created" in e for e in listed)


def test_create_with_the_same_name_replaces_the_old_token(path: Path) -> None:
    store = TokenStore(path)
    old = store.create("operator", "alice")
    new = store.create("monitor", "alice")
    assert store.verify(old) is None
    assert store.verify(new) == Identity("alice", Role.MONITOR)
    assert len(store.list()) == 1


def test_create_without_replace_refuses_an_existing_name(path: Path) -> None:
    store = TokenStore(path)
    old = store.create("operator", "alice")
    with pytest.raises(ParameterError, match=r"alice.*exists"):
        store.create("operator", "alice", replace=False)
    assert store.verify(old) == Identity("alice", Role.OPERATOR)


def test_create_without_a_name_picks_one_from_the_role(path: Path) -> None:
    store = TokenStore(path)
    token = store.create("monitor")
    ident = store.verify(token)
    assert ident is not None and ident.role == Role.MONITOR and ident.name.startswith("monitor-")


def test_a_token_made_by_another_store_object_is_seen_at_once(path: Path) -> None:
    server = TokenStore(path)
    assert server.verify("pn_o_nothing") is None  # the server has read the (missing) file
    TokenStore(path).create("operator", "alice")
    assert server.verify("pn_o_nothing") is None  # ... and now the one-entry file
    cli = TokenStore(path)
    bob = cli.create("operator", "bob")
    assert server.verify(bob) == Identity("bob", Role.OPERATOR)
    cli.revoke("bob")
    assert server.verify(bob) is None, "a token revoked elsewhere stops working at once"


def test_a_change_within_one_timestamp_tick_is_still_seen(path: Path) -> None:
    """File systems and kernels with coarse timestamps give two quick writes the same mtime: the
    store must notice the change anyway (a revoked token must not keep working)."""
    cli = TokenStore(path)
    alice = cli.create("operator", "alice")
    server = TokenStore(path)
    assert server.verify(alice) == Identity("alice", Role.OPERATOR)
    before = path.stat()
    cli.revoke("alice")
    bob = cli.create("operator", "bob")
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))  # the same tick as the first write
    assert server.verify(alice) is None, "a revoked token still verifies: the change went unnoticed"
    assert server.verify(bob) == Identity("bob", Role.OPERATOR)


@pytest.mark.parametrize("role", ["admin", "Operator ", "", "root"])
def test_an_unknown_role_is_refused_naming_the_valid_ones(path: Path, role: str) -> None:
    with pytest.raises(ParameterError, match="operator, monitor") as exc:
        TokenStore(path).create(role, "alice")
    assert repr(role) in str(exc.value)
    assert not path.exists(), "nothing is written for a refused token"


@pytest.mark.parametrize("name", ["has space", "semi;colon", "a/b", "x" * 65, "\u00e9t\u00e9\n"])
def test_a_bad_name_is_refused_saying_what_is_allowed(path: Path, name: str) -> None:
    with pytest.raises(ParameterError, match="1-64 letters, digits") as exc:
        TokenStore(path).create("operator", name)
    assert repr(name) in str(exc.value)
    assert not path.exists()


@pytest.mark.parametrize("name", ["alice", "a", "bob.smith@or-2", "x" * 64, "op_1"])
def test_good_names_are_accepted(path: Path, name: str) -> None:
    store = TokenStore(path)
    assert store.verify(store.create("operator", name)) == Identity(name, Role.OPERATOR)


def test_a_corrupt_store_is_a_clear_parameter_error(path: Path) -> None:
    path.write_text("{not json")
    with pytest.raises(ParameterError, match="not a token store"):
        TokenStore(path).verify("pn_o_x")


def test_an_entry_with_an_unknown_role_verifies_as_no_one(path: Path) -> None:
    token = "pn_x_handmade"
    entry = {"name": "eve", "role": "superuser", "sha256": hashlib.sha256(token.encode()).hexdigest()}
    path.write_text(json.dumps({"version": 1, "tokens": [entry]}))
    assert TokenStore(path).verify(token) is None
