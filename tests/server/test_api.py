"""The console's HTTP API against a real stack (``pneuma robot`` + ``pneuma server``): every endpoint of
the contract, who may do what, the lease, input validation, the robot's refusals, the audit log and
the state stream."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from datetime import UTC, datetime
from typing import Any

import numpy as np
import pytest
from conftest import ROBOT, Response, Stack
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.client.link import OFFLINE_AFTER_S
from pneuma.server.access.tokens import TokenStore
from pneuma.server.home import tokens_path
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.protocol import State
from websockets.sync.client import ClientConnection, connect
from websockets.sync.connection import Connection

BASE = f"/api/robots/{ROBOT}"


# ------------------------------------------------------------------------------------- helpers
def take(s: Stack, who: str = "alice", takeover: bool = False) -> Response:
    return s.call("POST", f"{BASE}/lease", {"takeover": True} if takeover else None, who=who)


def holder(s: Stack) -> str | None:
    r = s.call("GET", f"{BASE}/lease", who="carol")
    assert r.status == 200, r.body
    return r.body["holder"]


def op_state(s: Stack) -> dict[str, Any]:
    return s.state()["operating_state"]


def info(s: Stack) -> dict[str, Any]:
    r = s.call("GET", f"{BASE}/info", who="carol")
    assert r.status == 200, r.body
    return r.body


def detail(r: Response) -> str:
    assert isinstance(r.body, dict) and isinstance(r.body.get("detail"), str), r.body
    return r.body["detail"]


def audit_file(s: Stack) -> list[dict[str, Any]]:
    path = s.home / "audit.jsonl"
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []


def audit_since(s: Stack, n_before: int) -> list[dict[str, Any]]:
    return audit_file(s)[n_before:]


def commands(s: Stack) -> list[tuple[str, str, Any]]:
    """A representative command set (method, path, body): verbs, bodies, the lease, the pivot."""
    beta = op_state(s)["haptic_gain_max"] * 0.5
    return [
        ("POST", "/enable", None),
        ("POST", "/home", None),
        ("POST", "/mode", {"mode": "hold"}),
        ("POST", "/pause", None),
        ("POST", "/resume", None),
        ("POST", "/rcm/register", None),
        ("PUT", "/grip", {"closure": 0.3}),
        ("PUT", "/haptic_gain", {"beta": beta}),
        ("PUT", "/hand_guide_force", {"force": [0.0, 0.0, 0.0]}),
        ("PUT", "/pivot", {"yaw_rad": 0.0, "pitch_rad": 0.0, "depth_m": 0.08, "roll_rad": 0.0}),
        ("POST", "/pivot/nudge", {"d_yaw_rad": 0.01}),
        ("POST", "/disable", None),
    ]


def ws_url(s: Stack, query: str = "") -> str:
    return s.base.replace("http://", "ws://", 1) + f"{BASE}/stream{query}"


def ws_connect(url: str, **kw: Any) -> ClientConnection:
    return connect(url, open_timeout=10, proxy=None, **kw)


def collect(ws: Connection, seconds: float, most: int | None = None) -> list[tuple[float, dict[str, Any]]]:
    """What the stream sends within ``seconds`` (or until ``most`` messages), with arrival times."""
    out: list[tuple[float, dict[str, Any]]] = []
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0 and (most is None or len(out) < most):
        try:
            msg = ws.recv(timeout=left)
        except TimeoutError:
            break
        assert isinstance(msg, str)
        out.append((time.monotonic(), json.loads(msg)))
    return out


@pytest.fixture
def leased(clean: Stack) -> Iterator[Stack]:
    """The clean stack with alice holding the lease."""
    r = take(clean)
    assert r.status == 200, r.body
    yield clean


# --------------------------------------------------------------------------------- read routes
def test_health_needs_no_token_and_counts_the_robots(stack: Stack) -> None:
    r = stack.call("GET", "/api/health")
    assert r.status == 200
    assert r.body["ok"] is True
    assert r.body["schema_version"] == P.SCHEMA_VERSION
    assert r.body["robots"] >= 1


def test_robots_lists_each_robot_with_its_id_state_lease_and_links(clean: Stack) -> None:
    r = clean.call("GET", "/api/robots", who="carol")
    assert r.status == 200
    assert isinstance(r.body, list)
    mine = [x for x in r.body if x["id"] == ROBOT]
    assert len(mine) == 1
    summary = P.RobotSummary.model_validate_json(json.dumps(mine[0]))
    assert summary.online and summary.io == "sim" and summary.state == P.State.DISABLED
    assert summary.age_s is not None and 0.0 <= summary.age_s < OFFLINE_AFTER_S  # its freshness
    assert summary.lease.holder is None
    assert summary.operator_url == f"{clean.base}/robots/{ROBOT}/operator"
    assert summary.monitor_url == f"{clean.base}/robots/{ROBOT}/monitor"
    take(clean)
    again = clean.call("GET", "/api/robots", who="carol").body
    assert [x["lease"]["holder"] for x in again if x["id"] == ROBOT] == ["alice"]


def test_state_is_a_robot_state_view_of_the_live_robot(clean: Stack) -> None:
    r = clean.call("GET", f"{BASE}/state", who="carol")
    assert r.status == 200
    view = P.RobotStateView.model_validate_json(json.dumps(r.body))
    assert view.id == ROBOT and view.online
    assert view.operating_state is not None and view.operating_state.state == P.State.DISABLED
    assert view.arm_js is not None and len(view.arm_js) == len(info(clean)["arm_joint_names"])
    assert view.age_s is not None and view.age_s < 1.0
    seq = view.operating_state.seq
    clean.wait_state(lambda v: v["operating_state"]["seq"] > seq, timeout=3)  # the view follows the robot


def test_info_describes_the_robot_and_its_limits(stack: Stack) -> None:
    body = info(stack)
    ri = P.RobotInfo.model_validate_json(json.dumps(body))
    assert ri.robot_id == ROBOT and ri.io == "sim"
    assert ri.pivot_limits.depth_m[0] < ri.pivot_limits.depth_m[1]
    assert ri.haptic_gain_max == pytest.approx(op_state(stack)["haptic_gain_max"])


@pytest.mark.parametrize(
    "path", ["/api/robots", f"{BASE}/state", f"{BASE}/info", f"{BASE}/lease", "/api/audit"]
)
@pytest.mark.parametrize("token", [None, "", "pn_o_not-a-token", "x" * 5000])
def test_reading_without_a_valid_token_is_401(stack: Stack, path: str, token: str | None) -> None:
    r = stack.call("GET", path, token=token)
    assert r.status == 401, r.body
    assert "token" in detail(r)
    assert r.headers.get("www-authenticate", r.headers.get("WWW-Authenticate")) == "Bearer"


def test_a_token_made_while_the_server_runs_works_at_once_and_revoking_it_stops_it(stack: Stack) -> None:
    store = TokenStore(tokens_path(stack.home))
    token = store.create("monitor", "dave-api-test")
    try:
        r = stack.call("GET", "/api/robots", token=token)
        assert r.status == 200, r.body
    finally:
        store.revoke("dave-api-test")
    assert stack.call("GET", "/api/robots", token=token).status == 401


# --------------------------------------------------------------------------------- role matrix
@pytest.mark.parametrize(
    ("caller", "status", "reason"),
    [
        ("none", 401, "token"),
        ("bad", 401, "token"),
        ("carol", 403, "monitor"),
        ("alice-no-lease", 409, "take the lease first"),
        ("alice-bob-holds", 409, "bob holds control"),
    ],
)
def test_commands_are_refused_by_role_and_lease(clean: Stack, caller: str, status: int, reason: str) -> None:
    s = clean
    if caller == "alice-bob-holds":
        assert take(s, "bob").status == 200
    before = op_state(s)
    n_audit = len(audit_file(s))
    cmds = commands(s)
    for method, path, body in cmds:
        if caller == "none":
            r = s.call(method, BASE + path, body)
        elif caller == "bad":
            r = s.call(method, BASE + path, body, token="pn_o_" + "A" * 43)
        else:
            r = s.call(method, BASE + path, body, who=caller.split("-")[0])
        assert r.status == status, (method, path, r.status, r.body)
        assert reason in detail(r), (path, detail(r))
    after = op_state(s)
    assert after["state"] == before["state"] == "DISABLED", "no refused command reached the robot"
    assert after["haptic_gain"] == before["haptic_gain"]
    assert holder(s) == ("bob" if caller == "alice-bob-holds" else None)
    if status in (403, 409):
        refused = [e for e in audit_since(s, n_audit) if e["robot"] == ROBOT and not e["ok"]]
        assert len(refused) == len(cmds), "each refused command is audited"
        assert all(e["who"] == caller.split("-")[0] for e in refused)


def test_the_lease_holder_runs_each_command(leased: Stack) -> None:
    s = leased
    beta = op_state(s)["haptic_gain_max"] * 0.5
    steps: list[tuple[str, str, Any, str | None]] = [
        ("POST", "/enable", None, "ENABLED"),
        ("POST", "/home", None, "ENABLED"),
        ("POST", "/mode", {"mode": "hand-guide"}, "ENABLED"),
        ("PUT", "/hand_guide_force", {"force": [0.0, 0.0, 0.0]}, None),
        ("POST", "/mode", {"mode": "hold"}, "ENABLED"),
        ("POST", "/pause", None, "PAUSED"),
        ("POST", "/resume", None, "ENABLED"),
        ("PUT", "/grip", {"closure": 0.3}, None),
        ("PUT", "/haptic_gain", {"beta": beta}, None),
        ("POST", "/disable", None, "DISABLED"),
    ]
    verbs = {"/rcm/register": "register_rcm", "/haptic_gain": "haptic_gain"}
    for method, path, body, expect in steps:
        r = s.call(method, BASE + path, body, who="alice")
        assert r.status == 200, (path, r.body)
        result = P.CommandResult.model_validate_json(json.dumps(r.body))
        assert result.ok and result.command == verbs.get(path, path.strip("/"))
        if expect is not None:
            assert result.state is not None and result.state.state == expect, (path, result.state)
    st = op_state(s)
    assert st["state"] == "DISABLED"
    assert st["haptic_gain"] == pytest.approx(beta)
    assert st["mode"] == "hold"


def test_the_holder_registers_an_rcm_then_sets_and_nudges_the_pivot(leased: Stack) -> None:
    s = leased
    assert s.call("POST", f"{BASE}/enable", who="alice").status == 200
    assert s.call("POST", f"{BASE}/home", who="alice").status == 200
    s.wait_state(lambda v: not v["operating_state"]["is_busy"], timeout=20)
    deadline = time.monotonic() + 15
    while (r := s.call("POST", f"{BASE}/rcm/register", who="alice")).status != 200:
        assert r.status == 409 and "still" in detail(r), r.body
        assert time.monotonic() < deadline, r.body
        time.sleep(0.2)
    assert r.body["state"]["rcm_registered"] is True
    assert s.call("POST", f"{BASE}/mode", {"mode": "pivot"}, who="alice").status == 200

    target = {"yaw_rad": math.radians(5), "pitch_rad": 0.0, "depth_m": 0.08, "roll_rad": 0.0}
    r = s.call("PUT", f"{BASE}/pivot", target, who="alice")
    assert r.status == 200, r.body
    assert r.body["console_target"] == pytest.approx(list(target.values()))
    r = s.call("POST", f"{BASE}/pivot/nudge", {"d_yaw_rad": 0.02, "d_depth_m": -0.005}, who="alice")
    assert r.status == 200, r.body
    expect = [target["yaw_rad"] + 0.02, 0.0, 0.075, 0.0]
    assert r.body["console_target"] == pytest.approx(expect)

    lim = info(s)["pivot_limits"]
    for _ in range(30):  # far past the depth limit: the nudge stops at it
        r = s.call("POST", f"{BASE}/pivot/nudge", {"d_depth_m": 0.02}, who="alice")
        assert r.status == 200, r.body
    assert r.body["console_target"][2] == pytest.approx(lim["depth_m"][1])

    r = s.call("PUT", f"{BASE}/pivot", {**target, "depth_m": lim["depth_m"][1] + 0.05}, who="alice")
    assert r.status == 422
    still = s.state()["console_target"]
    assert still[2] == pytest.approx(lim["depth_m"][1]), "a refused target changes nothing"
    assert s.call("POST", f"{BASE}/pivot/nudge", {"d_yaw_rad": 0.01}, who="carol").status == 403
    assert s.call("POST", f"{BASE}/pivot/nudge", {"d_yaw_rad": 0.01}, who="bob").status == 409


# ---------------------------------------------------------------------------------------- lease
def test_taking_the_lease_makes_the_caller_its_holder(clean: Stack) -> None:
    r = take(clean)
    assert r.status == 200
    lease = P.LeaseInfo.model_validate_json(json.dumps(r.body))
    assert lease.holder == "alice" and lease.via == "api"
    assert lease.expires_in_s is not None and lease.expires_in_s > 0
    assert holder(clean) == "alice"
    assert clean.state()["lease"]["holder"] == "alice"
    assert take(clean).status == 200, "taking it again is harmless"
    assert holder(clean) == "alice"


def test_taking_a_held_lease_without_takeover_is_409_naming_the_holder(clean: Stack) -> None:
    assert take(clean, "alice").status == 200
    r = take(clean, "bob")
    assert r.status == 409
    assert "alice" in detail(r) and "takeover" in detail(r)
    r = clean.call("POST", f"{BASE}/lease", {"takeover": False}, who="bob")
    assert r.status == 409 and "alice" in detail(r)
    assert holder(clean) == "alice"


def test_takeover_moves_the_lease_and_the_old_holder_can_no_longer_command(clean: Stack) -> None:
    s = clean
    assert take(s, "alice").status == 200
    n_audit = len(audit_file(s))
    r = take(s, "bob", takeover=True)
    assert r.status == 200 and r.body["holder"] == "bob"
    assert holder(s) == "bob"
    refused = s.call("POST", f"{BASE}/enable", who="alice")
    assert refused.status == 409 and "bob" in detail(refused)
    assert s.call("POST", f"{BASE}/disable", who="bob").status == 200
    entries = audit_since(s, n_audit)
    takeover = [e for e in entries if e["what"] == "lease takeover"]
    assert len(takeover) == 1 and takeover[0]["who"] == "bob" and takeover[0]["ok"]
    assert "alice" in json.dumps(takeover[0]), "the audit says from whom the lease was taken"


def test_release_by_someone_other_than_the_holder_is_refused(clean: Stack) -> None:
    assert take(clean, "alice").status == 200
    r = clean.call("DELETE", f"{BASE}/lease", who="bob")
    assert r.status == 409 and "alice" in detail(r)
    assert clean.call("DELETE", f"{BASE}/lease", who="carol").status == 403
    assert holder(clean) == "alice"


def test_release_by_the_holder_frees_the_lease(clean: Stack) -> None:
    assert take(clean, "alice").status == 200
    r = clean.call("DELETE", f"{BASE}/lease", who="alice")
    assert r.status == 200 and r.body["holder"] is None
    assert holder(clean) is None
    refused = clean.call("POST", f"{BASE}/enable", who="alice")
    assert refused.status == 409 and "take the lease first" in detail(refused)


def test_a_monitor_cannot_take_the_lease(clean: Stack) -> None:
    r = take(clean, "carol")
    assert r.status == 403 and "monitor" in detail(r)
    assert take(clean, "carol", takeover=True).status == 403
    assert holder(clean) is None


# ---------------------------------------------------------------------------------------- 404s
@pytest.mark.parametrize(
    ("method", "path", "body"),
    [
        ("GET", "/state", None),
        ("GET", "/info", None),
        ("GET", "/lease", None),
        ("POST", "/lease", None),
        ("DELETE", "/lease", None),
        ("POST", "/enable", None),
        ("POST", "/estop", None),
        ("POST", "/rcm/register", None),
        ("PUT", "/haptic_gain", {"beta": 0.1}),
        ("PUT", "/pivot", {"yaw_rad": 0.0, "pitch_rad": 0.0, "depth_m": 0.08}),
        ("POST", "/pivot/nudge", {"d_yaw_rad": 0.01}),
    ],
)
def test_an_unknown_robot_is_404_listing_the_robots(stack: Stack, method: str, path: str, body: Any) -> None:
    r = stack.call(method, f"/api/robots/nosuch{path}", body, who="alice")
    assert r.status == 404, r.body
    assert "nosuch" in detail(r) and ROBOT in detail(r)


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("POST", f"{BASE}/frobnicate"),
        ("POST", f"{BASE}/rcm/unregister"),
        ("PUT", f"{BASE}/warp_drive"),
        ("GET", "/api/nothing"),
        ("GET", f"{BASE}/state/extra"),
    ],
)
def test_an_unknown_path_is_404(stack: Stack, method: str, path: str) -> None:
    r = stack.call(method, path, {}, who="alice")
    assert r.status == 404, r.body
    assert detail(r)


# ---------------------------------------------------------------------------------------- 422s
@pytest.mark.parametrize(
    ("method", "path", "raw", "words"),
    [
        ("PUT", "/haptic_gain", b'{"beta": 0.5', ["JSON"]),
        ("PUT", "/haptic_gain", b"{beta: 0.5}", ["JSON"]),
        ("PUT", "/haptic_gain", b'{"beta": "high"}', ["beta", "number"]),
        ("PUT", "/haptic_gain", b'{"beta": NaN}', ["beta", "finite"]),
        ("PUT", "/haptic_gain", b'{"beta": Infinity}', ["beta", "finite"]),
        ("PUT", "/haptic_gain", b'{"beta": -1e999}', ["beta", "finite"]),
        ("PUT", "/haptic_gain", b'{"beta": -0.5}', ["beta", "greater than or equal to 0"]),
        ("PUT", "/haptic_gain", b'{"beta": 0.5, "gamma": 1}', ["gamma"]),
        ("PUT", "/haptic_gain", b"{}", ["beta", "required"]),
        ("PUT", "/haptic_gain", b"[0.5]", ["body"]),
        ("PUT", "/grip", b'{"closure": 1.5}', ["closure", "less than or equal to 1"]),
        ("PUT", "/grip", b'{"closure": true}', ["closure"]),
        ("PUT", "/hand_guide_force", b'{"force": [100, 0, 0]}', ["force", "50 N"]),
        ("PUT", "/hand_guide_force", b'{"force": [0, 0]}', ["force", "3"]),
        ("POST", "/mode", b'{"mode": "fly"}', ["mode", "hold", "hand-guide", "pivot", "teleop"]),
        ("POST", "/mode", b'{"mode": 3}', ["mode"]),
        ("POST", "/mode", b'{"mode": "hold", "speed": 2}', ["speed"]),
        ("POST", "/lease", b'{"takeover": "yes"}', ["takeover", "boolean"]),
        ("POST", "/lease", b'{"takeover": true, "force": true}', ["force"]),
        ("PUT", "/pivot", b'{"yaw_rad": 0, "pitch_rad": 0}', ["depth_m", "required"]),
        ("PUT", "/pivot", b'{"yaw_rad": "0", "pitch_rad": 0, "depth_m": 0.08}', ["yaw_rad"]),
        ("PUT", "/pivot", b'{"yaw_rad": 0, "pitch_rad": 0, "depth_m": NaN}', ["depth_m", "finite"]),
        ("PUT", "/pivot", b'{"yaw_rad": 0, "pitch_rad": 0, "depth_m": 0.08, "z": 1}', ["z"]),
        ("POST", "/pivot/nudge", b'{"d_depth_m": 0.5}', ["d_depth_m", "0.02"]),
        ("POST", "/pivot/nudge", b'{"d_yaw": 0.1}', ["d_yaw"]),
    ],
)
def test_bad_input_is_422_saying_what_was_wrong(
    leased: Stack, method: str, path: str, raw: bytes, words: list[str]
) -> None:
    n_audit = len(audit_file(leased))
    r = leased.call(method, BASE + path, raw=raw, who="alice")
    assert r.status == 422, r.body
    for w in words:
        assert w in detail(r), (w, detail(r))
    assert op_state(leased)["state"] == "DISABLED"
    assert holder(leased) == "alice"
    assert not [e for e in audit_since(leased, n_audit) if e["ok"]], "nothing was done"


def test_a_pivot_outside_the_limits_is_422_with_the_valid_range(leased: Stack) -> None:
    lim = info(leased)["pivot_limits"]
    lo, hi = lim["depth_m"]
    r = leased.call("PUT", f"{BASE}/pivot", {"yaw_rad": 0, "pitch_rad": 0, "depth_m": hi + 0.1}, who="alice")
    assert r.status == 422
    assert "depth" in detail(r) and f"{(hi + 0.1) * 1000:.1f} mm outside [" in detail(r)
    assert f", {hi * 1000:.0f}] mm" in detail(r), "the message gives the valid depths"
    ylo, yhi = lim["yaw_rad"]
    too_far = {"yaw_rad": yhi + 0.2, "pitch_rad": 0, "depth_m": lo}
    r = leased.call("PUT", f"{BASE}/pivot", too_far, who="alice")
    assert r.status == 422
    assert "yaw" in detail(r) and f"[{math.degrees(ylo):.1f}, {math.degrees(yhi):.1f}] deg" in detail(r)
    entries = [e for e in audit_file(leased)[-2:] if e["what"] == "pivot"]
    assert len(entries) == 2 and not any(e["ok"] for e in entries), "refused setpoints are audited"


def test_audit_n_must_be_an_integer(stack: Stack) -> None:
    r = stack.call("GET", "/api/audit?n=many", who="carol")
    assert r.status == 422 and "n" in detail(r)


def test_a_missing_token_is_401_even_with_a_malformed_body(stack: Stack) -> None:
    for raw in (b'{"beta": 0.5', b"\xff\xfe", b'{"beta": NaN}', b'{"beta": "x"}'):
        r = stack.call("PUT", f"{BASE}/haptic_gain", raw=raw)
        assert r.status == 401, (raw, r.status, r.body)


@pytest.mark.parametrize(
    ("method", "path", "raw"),
    [
        ("PUT", f"{BASE}/haptic_gain", b"\xff\xfe\xfd"),
        ("PUT", f"{BASE}/haptic_gain", b"[" * 100_000),
        ("PUT", f"{BASE}/haptic_gain", b'{"beta": ' + b"9" * 5000 + b"}"),
        ("PUT", f"{BASE}/haptic_gain", b'{"beta": 1e400}'),
        ("PUT", f"{BASE}/haptic_gain", b"null"),
        ("PUT", f"{BASE}/haptic_gain", b'"beta"'),
        ("PUT", f"{BASE}/pivot", b'{"yaw_rad": {"a": 1}, "pitch_rad": [], "depth_m": null}'),
        ("POST", f"{BASE}/mode", b'{"mode": null}'),
        ("POST", f"{BASE}/lease", b"[]"),
        ("GET", "/api/audit?n=-5", None),
        ("GET", "/api/audit?n=99999999999999999999999999", None),
        ("GET", "/api/robots/%00/state", None),
        ("GET", "/api/robots/%C3%A9%2F../state", None),
        ("POST", "/api/robots/" + "x" * 3000 + "/enable", None),
    ],
)
def test_nothing_a_client_sends_is_a_500(leased: Stack, method: str, path: str, raw: bytes | None) -> None:
    r = leased.call(method, path, raw=raw, who="alice")
    assert 200 <= r.status < 500, (r.status, r.body)
    if r.status >= 400:
        assert detail(r)
    assert leased.call("GET", "/api/health").status == 200


def test_audit_n_is_clamped(stack: Stack) -> None:
    take(stack, "alice")
    stack.call("DELETE", f"{BASE}/lease", who="alice")
    assert len(stack.call("GET", "/api/audit?n=1", who="carol").body) == 1
    assert len(stack.call("GET", "/api/audit?n=0", who="carol").body) == 1
    many = stack.call("GET", "/api/audit?n=100000", who="carol").body
    assert 2 <= len(many) <= 1000


# ------------------------------------------------------------------------------- robot refusals
def test_registering_the_rcm_while_disabled_is_409_with_the_robots_reason(leased: Stack) -> None:
    st = op_state(leased)
    assert st["register_rcm_allowed"] is False
    r = leased.call("POST", f"{BASE}/rcm/register", who="alice")
    assert r.status == 409
    assert "DISABLED" in detail(r) and "ENABLED" in detail(r)
    assert detail(r) == st["register_rcm_reason"], "the robot's own reason, as its state gives it"
    assert op_state(leased)["rcm_registered"] is st["rcm_registered"]


@pytest.mark.parametrize(
    ("method", "path", "body", "words"),
    [
        ("POST", "/mode", {"mode": "pivot"}, ["mode changes need ENABLED", "DISABLED"]),
        ("POST", "/home", None, ["home needs ENABLED", "DISABLED"]),
        ("POST", "/resume", None, ["resume is not allowed in DISABLED"]),
        ("POST", "/pause", None, ["pause is not allowed in DISABLED"]),
        ("PUT", "/pivot", {"yaw_rad": 0, "pitch_rad": 0, "depth_m": 0.08}, ["pivot mode", "DISABLED"]),
    ],
)
def test_a_command_the_robot_refuses_is_409_with_its_reason(
    leased: Stack, method: str, path: str, body: Any, words: list[str]
) -> None:
    r = leased.call(method, BASE + path, body, who="alice")
    assert r.status == 409, r.body
    for w in words:
        assert w in detail(r), (w, detail(r))
    assert op_state(leased)["state"] == "DISABLED"


def test_a_haptic_gain_above_the_stability_limit_is_409_and_changes_nothing(leased: Stack) -> None:
    st = op_state(leased)
    limit, gain = st["haptic_gain_max"], st["haptic_gain"]
    for beta in (limit * 1.5, limit + 0.05, 1e6):
        r = leased.call("PUT", f"{BASE}/haptic_gain", {"beta": beta}, who="alice")
        assert r.status == 409, r.body
        assert "stability limit" in detail(r) and f"{limit:.2f}" in detail(r)
    assert op_state(leased)["haptic_gain"] == gain
    try:
        r = leased.call("PUT", f"{BASE}/haptic_gain", {"beta": limit}, who="alice")
        assert r.status == 200, "the limit itself is allowed"
        assert r.body["state"]["haptic_gain"] == pytest.approx(limit)
    finally:
        leased.call("PUT", f"{BASE}/haptic_gain", {"beta": gain}, who="alice")


# ------------------------------------------------------------------------------------- estop
@pytest.mark.parametrize("someone_holds", [True, False])
def test_any_operator_may_estop_without_the_lease_and_it_leaves_fault(
    clean: Stack, someone_holds: bool
) -> None:
    s = clean
    if someone_holds:
        assert take(s, "alice").status == 200
        assert s.call("POST", f"{BASE}/enable", who="alice").status == 200
    r = s.call("POST", f"{BASE}/estop", who="bob")
    assert r.status == 200, r.body
    assert r.body["state"]["state"] == "FAULT"
    st = s.wait_state(lambda v: v["operating_state"]["state"] == "FAULT", timeout=3)["operating_state"]
    assert "estop" in st["faults"]
    assert holder(s) == ("alice" if someone_holds else None), "an estop does not take the lease"
    refused = s.call("POST", f"{BASE}/enable", who="bob")
    assert refused.status == 409, "only the lease's holder may enable again"


def test_a_monitor_may_not_estop(clean: Stack) -> None:
    r = clean.call("POST", f"{BASE}/estop", who="carol")
    assert r.status == 403
    assert op_state(clean)["state"] == "DISABLED"


# ------------------------------------------------------------------------------------- audit
def test_every_command_is_audited_with_time_who_what_and_result(clean: Stack) -> None:
    s = clean
    n_audit = len(audit_file(s))
    t0 = time.time()
    assert take(s, "alice").status == 200
    assert s.call("POST", f"{BASE}/enable", who="alice").status == 200
    assert s.call("POST", f"{BASE}/enable", who="carol").status == 403
    assert s.call("POST", f"{BASE}/enable", who="bob").status == 409
    too_high = op_state(s)["haptic_gain_max"] * 2
    assert s.call("PUT", f"{BASE}/haptic_gain", {"beta": too_high}, who="alice").status == 409
    assert s.call("POST", f"{BASE}/disable", who="alice").status == 200
    t1 = time.time()

    got = [(e["who"], e["what"], e["ok"]) for e in audit_since(s, n_audit) if e["robot"] == ROBOT]
    assert got == [
        ("alice", "lease", True),
        ("alice", "enable", True),
        ("carol", "enable", False),
        ("bob", "enable", False),
        ("alice", "haptic_gain", False),
        ("alice", "disable", True),
    ]
    entries = audit_since(s, n_audit)
    for e in entries:
        stamp = datetime.strptime(e["time"], "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=UTC).timestamp()
        assert t0 - 1.0 <= stamp <= t1 + 1.0
        assert e["via"] == "api"
    by_what = {(e["who"], e["what"]): e for e in entries}
    assert by_what[("alice", "enable")]["result"] == "ok"
    assert "monitor" in by_what[("carol", "enable")]["result"]
    assert "alice holds control" in by_what[("bob", "enable")]["result"]
    assert "stability limit" in by_what[("alice", "haptic_gain")]["result"]
    assert by_what[("alice", "haptic_gain")]["payload"] == {"beta": too_high}

    r = s.call("GET", f"/api/audit?n={len(entries)}", who="carol")
    assert r.status == 200
    assert r.body == entries, "GET /api/audit is the tail of the log file"


# ------------------------------------------------------------------------------------- openapi
def test_openapi_lists_the_contract_paths(stack: Stack) -> None:
    r = stack.call("GET", "/openapi.json")
    assert r.status == 200
    paths = r.body["paths"]
    rid = "/api/robots/{robot_id}"
    expected = {
        "/api/health": {"get"},
        "/api/robots": {"get"},
        f"{rid}/state": {"get"},
        f"{rid}/lease": {"post", "delete"},
        **{f"{rid}/{verb}": {"post"} for verb in ("enable", "disable", "pause", "resume", "estop", "home")},
        f"{rid}/mode": {"post"},
        f"{rid}/rcm/register": {"post"},
        f"{rid}/haptic_gain": {"put"},
        f"{rid}/pivot": {"put"},
        f"{rid}/pivot/nudge": {"post"},
        f"{rid}/grip": {"put"},
        f"{rid}/hand_guide_force": {"put"},
        "/api/audit": {"get"},
    }
    for path, methods in expected.items():
        assert path in paths, f"{path} missing from the OpenAPI document"
        assert methods <= set(paths[path]), (path, set(paths[path]))
    pivot_body = paths[f"{rid}/pivot"]["put"]["requestBody"]["content"]["application/json"]["schema"]
    assert pivot_body["$ref"].endswith("/PivotSetpoint")
    schemas = r.body["components"]["schemas"]
    pivot_fields = set(schemas["PivotSetpoint"]["properties"])
    assert pivot_fields == {"yaw_rad", "pitch_rad", "depth_m", "roll_rad", "made_ms"}
    required = set(schemas["PivotSetpoint"]["required"])
    assert required == {"yaw_rad", "pitch_rad", "depth_m"}, "roll and made_ms are optional"
    assert not [p for p in paths if not p.startswith("/api/")], "only the API is documented"


# -------------------------------------------------------------------------------------- stream
def test_the_stream_sends_state_views_at_about_the_requested_rate(stack: Stack) -> None:
    """At 4 and 20 Hz: state views, each the robot's latest, at the requested rate (the median gap
    between arrivals over 10 and 30 messages, so that a stall of the host bunches a few but does not
    move the figure)."""
    rates = {}
    for hz, n in ((4.0, 10), (20.0, 30)):
        with ws_connect(ws_url(stack, f"?token={stack.tokens['carol']}&hz={hz:g}")) as ws:
            msgs = collect(ws, 30.0, n)
        assert len(msgs) == n, (hz, len(msgs))
        for _, m in msgs:
            view = P.RobotStateView.model_validate_json(json.dumps(m))
            assert view.id == ROBOT and view.operating_state is not None
        seqs = [m["operating_state"]["seq"] for _, m in msgs]
        assert seqs == sorted(seqs) and seqs[-1] > seqs[0], "each message is the robot's latest state"
        rates[hz] = 1.0 / float(np.median(np.diff([t for t, _ in msgs])))
    for hz, rate in rates.items():
        assert 0.5 * hz <= rate <= 1.3 * hz, rates


def test_the_stream_accepts_a_bearer_header_and_follows_the_lease(clean: Stack) -> None:
    headers = {"Authorization": f"Bearer {clean.tokens['alice']}"}
    with ws_connect(ws_url(clean, "?hz=20"), additional_headers=headers) as ws:
        first = json.loads(ws.recv(timeout=5))
        assert first["lease"]["holder"] is None
        assert take(clean, "alice").status == 200
        deadline = time.monotonic() + 5
        while json.loads(ws.recv(timeout=5))["lease"]["holder"] != "alice":
            assert time.monotonic() < deadline, "the stream never showed the new lease"


@pytest.mark.parametrize(
    ("query", "status", "words"),
    [
        ("", 401, "token"),
        ("?token=pn_o_bogus", 401, "token"),
        ("?token={carol}&hz=100", 422, "hz"),
        ("?token={carol}&hz=fast", 422, "hz"),
        ("?token={carol}&hz=nan", 422, "hz"),
    ],
)
def test_the_stream_refuses_a_bad_request_with_its_status(
    stack: Stack, query: str, status: int, words: str
) -> None:
    url = ws_url(stack, query.format(carol=stack.tokens["carol"]))
    with pytest.raises(InvalidStatus) as exc, ws_connect(url) as ws:
        ws.recv(timeout=3)
    resp = exc.value.response
    assert resp.status_code == status, (resp.status_code, resp.body)
    assert words in json.loads(resp.body or b"{}")["detail"]


def test_the_stream_of_an_unknown_robot_is_404(stack: Stack) -> None:
    url = ws_url(stack, f"?token={stack.tokens['carol']}").replace(f"/{ROBOT}/", "/nosuch/")
    with pytest.raises(InvalidStatus) as exc, ws_connect(url):
        pass
    assert exc.value.response.status_code == 404
    assert ROBOT in json.loads(exc.value.response.body or b"{}")["detail"]


def test_closing_the_stream_leaves_the_server_serving(stack: Stack) -> None:
    for _ in range(3):
        with ws_connect(ws_url(stack, f"?token={stack.tokens['carol']}&hz=50")) as ws:
            ws.recv(timeout=5)
    with ws_connect(ws_url(stack, f"?token={stack.tokens['carol']}&hz=50")) as ws:
        ws.recv(timeout=5)
        ws.close()
        # The server answered the close handshake (a 1000 close frame came back).
        assert ws.protocol.state is State.CLOSED
        assert ws.protocol.close_rcvd is not None and ws.protocol.close_rcvd.code == 1000
        # Frames already in flight before the close are still delivered, then the stream ends.
        with pytest.raises(ConnectionClosed):
            for _ in range(1000):
                ws.recv(timeout=1)
    assert stack.call("GET", "/api/health").status == 200
