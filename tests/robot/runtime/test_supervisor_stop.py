"""Stopping the supervisor: estop, disable, pause and vent, in lockstep with the simulated plant."""

from __future__ import annotations

import pytest
from _supervisor_rig import Rig, gauge_max, to_state
from pneuma.robot.protocol import Mode, State


def _prepare(rig: Rig, where: str) -> None:
    if where == "disabled":
        rig.run(0.05)
    elif where == "paused":
        to_state(rig, State.PAUSED)
    elif where == "pivot":
        p0 = rig.pivot()
        rig.stream(p0, 0.05)
    else:
        to_state(rig, State.ENABLED)
        assert rig.sup.set_mode(Mode(where)).ok
        rig.run(0.05)


@pytest.mark.parametrize("where", ["disabled", "paused", "hold", "hand-guide", "teleop", "pivot"])
def test_estop_vents_from_any_state_and_mode(where: str) -> None:
    """estop from any state or mode: FAULT with the fault 'estop' at once, every later exchange
    with the dump valve open, the chambers at ~0 gauge within 0.5 s; enable then works."""
    rig = Rig()
    _prepare(rig, where)
    assert gauge_max(rig) > 100e3  # the chambers hold air before
    assert rig.sup.estop().ok
    s = rig.snap()
    assert s.state == State.FAULT and "estop" in s.faults and s.mode == Mode.HOLD
    assert s.last_event == "estop"
    n = len(rig.io.vents)
    rig.run(0.5)
    assert all(rig.io.vents[n:])
    assert gauge_max(rig) < 5e3
    assert rig.snap().state == State.FAULT
    r = rig.sup.command("enable")
    assert r.ok, r.reason
    rig.tick(2)
    s = rig.snap()
    assert s.state == State.ENABLED and s.faults == [] and s.mode == Mode.HOLD
    assert not rig.io.vents[-1]
