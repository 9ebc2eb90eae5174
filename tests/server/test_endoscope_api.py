"""The simulated endoscope's pose through the HTTP API on a real console stack: the default beside the
RCM, set by an operator, refused with the valid range, and only by whoever may drive."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROBOT, Stack
from pneuma.robot.model.params.endoscope import ENDOSCOPE

SCOPE = f"/api/robots/{ROBOT}/endoscope"


def off(rcm: np.ndarray, *d: float) -> list[float]:
    """A point at an offset from the RCM (m, base), as the API takes it."""
    return [float(x) for x in rcm + np.array(d)]


def test_the_endoscope_defaults_beside_the_rcm_and_an_operator_sets_it(clean: Stack) -> None:
    s = clean
    r = s.call("GET", SCOPE, who="carol")  # a monitor may read it
    assert r.status == 200, r.body
    d = r.body
    assert d["default"] and d["set_by"] is None
    rcm = np.array(d["rcm_m"])
    np.testing.assert_allclose(d["position_m"], rcm + np.array(ENDOSCOPE.default_offset_m), atol=1e-9)
    assert d["direction"][1] > 0.8 and d["fov_rad"] == pytest.approx(ENDOSCOPE.default_fov_rad)
    try:
        pose = {
            "position_m": off(rcm, -0.04, -0.01, 0.05),
            "look_at_m": off(rcm, 0.0, 0.1, 0.0),
            "fov_rad": math.radians(45),
        }
        r = s.call("PUT", SCOPE, pose, who="alice")
        assert r.status == 200, r.body
        assert not r.body["default"] and r.body["set_by"] == "alice"
        got = s.call("GET", SCOPE, who="carol").body
        np.testing.assert_allclose(got["position_m"], pose["position_m"], atol=1e-12)
        np.testing.assert_allclose(got["look_at_m"], pose["look_at_m"], atol=1e-12)
        assert got["fov_rad"] == pytest.approx(math.radians(45))
        audit = s.call("GET", "/api/audit?n=20", who="carol").body
        assert any(e["what"] == "endoscope" and e["who"] == "alice" and e["ok"] for e in audit), audit
    finally:
        r = s.call("DELETE", SCOPE, who="alice")
    assert r.status == 200 and r.body["default"], r.body


def test_an_endoscope_pose_out_of_range_is_refused_with_what_is_valid(clean: Stack) -> None:
    s = clean
    before = s.call("GET", SCOPE, who="carol").body
    rcm = np.array(before["rcm_m"])
    far = {"position_m": off(rcm, 2.0, 0.0, 0.0), "look_at_m": off(rcm, 2.0, 0.1, 0.0)}
    r = s.call("PUT", SCOPE, far, who="alice")
    assert r.status == 422, r.body
    assert r.body["detail"].startswith("endoscope pose refused: position_m is 2000 mm from the RCM")
    assert "valid is within 400 mm of it" in r.body["detail"]
    wide = {"position_m": off(rcm, 0.05, 0, 0.04), "look_at_m": off(rcm, 0, 0.1, 0), "fov_rad": 3.0}
    r = s.call("PUT", SCOPE, wide, who="alice")
    assert r.status == 422 and "(20 to 100 deg)" in r.body["detail"], r.body
    r = s.call("PUT", SCOPE, {"position_m": [0.1, 0.2], "look_at_m": [0, 0, 0]}, who="alice")
    assert r.status == 422 and "position_m" in r.body["detail"], r.body
    assert s.call("GET", SCOPE, who="carol").body == before  # nothing moved


def test_only_whoever_may_drive_moves_the_endoscope(clean: Stack) -> None:
    s = clean
    rcm = np.array(s.call("GET", SCOPE, who="carol").body["rcm_m"])
    pose = {"position_m": off(rcm, 0.05, 0.0, 0.05), "look_at_m": off(rcm, 0.0, 0.12, 0.0)}
    r = s.call("PUT", SCOPE, pose, who="carol")
    assert r.status == 403 and "carol is a monitor" in r.body["detail"], r.body
    assert s.call("POST", f"/api/robots/{ROBOT}/lease", who="alice").status == 200
    r = s.call("PUT", SCOPE, pose, who="bob")
    assert r.status == 409 and "alice holds control" in r.body["detail"], r.body
    assert s.call("GET", SCOPE, who="carol").body["default"]
    r = s.call("DELETE", SCOPE, who="bob")
    assert r.status == 409, r.body
