"""``POST /api/robots/{id}/rcm/register`` with a method, through the console to a real robot process:
``auto`` before any hand-guiding is refused (409) with the robot's reason; an unknown method is a
422 naming the valid ones; without a body the route is the tip registration it was (test_api.py)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from conftest import ROBOT, Stack

BASE = f"/api/robots/{ROBOT}"


@pytest.fixture
def leased(clean: Stack) -> Iterator[Stack]:
    r = clean.call("POST", f"{BASE}/lease", {"takeover": False}, who="alice")
    assert r.status == 200, r.body
    yield clean


def test_auto_registration_is_refused_with_the_reason_and_unknown_methods_are_422(leased: Stack) -> None:
    s = leased
    assert s.call("POST", f"{BASE}/enable", who="alice").status == 200
    before = s.state()["rcm_m"]  # an earlier test on this shared robot may have registered one
    r = s.call("POST", f"{BASE}/rcm/register", {"method": "auto"}, who="alice")
    assert r.status == 409, r.body
    assert "shaft lines" in r.body["detail"] and "guide" in r.body["detail"], r.body
    assert s.state()["rcm_m"] == before, "a refused registration leaves the RCM as it was"
    r = s.call("POST", f"{BASE}/rcm/register", {"method": "laser"}, who="alice")
    assert r.status == 422, r.body
    assert "tip" in str(r.body) and "auto" in str(r.body)
