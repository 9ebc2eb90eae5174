"""The issue's done-when, through the API: take control, enable, register an RCM, pivot the tool."""

from __future__ import annotations

import math
import time

from conftest import ROBOT, Stack


def test_operator_registers_rcm_and_pivots_the_tool(clean: Stack) -> None:
    s = clean
    base = f"/api/robots/{ROBOT}"
    assert s.call("POST", f"{base}/lease", who="alice").status == 200
    assert s.call("POST", f"{base}/enable", who="alice").status == 200
    assert s.call("POST", f"{base}/home", who="alice").status == 200
    s.wait_state(lambda v: not v["operating_state"]["is_busy"], timeout=20)
    # the arm settles within about 3 s of home here; once in three runs of this module after
    # test_client's it kept moving past 15 s (not seen in lockstep): the joints are kept to say how
    deadline = time.monotonic() + 30
    seen: list[list[float]] = []
    while True:
        r = s.call("POST", f"{base}/rcm/register", who="alice")
        if r.status == 200 or time.monotonic() > deadline:
            break
        seen.append([round(math.degrees(q), 2) for q in s.state()["arm_js"] or []])
        time.sleep(0.2)
    assert r.status == 200, (r.body, "arm joints (deg) while refused, the last 10:", seen[-10:])
    assert s.call("POST", f"{base}/mode", {"mode": "pivot"}, who="alice").status == 200
    target = {"yaw_rad": math.radians(10), "pitch_rad": math.radians(-5), "depth_m": 0.08, "roll_rad": 0.0}
    r = s.call("PUT", f"{base}/pivot", target, who="alice")
    assert r.status == 200, r.body
    st = s.wait_state(
        lambda v: (
            v["pivot_measured"] is not None
            and abs(v["pivot_measured"][2] - 0.08) < 0.004
            and abs(v["pivot_measured"][0] - math.radians(10)) < math.radians(1.5)
        ),
        timeout=20,
    )
    assert st["operating_state"]["mode"] == "pivot"
    assert st["rcm_error_m"] < 0.003
