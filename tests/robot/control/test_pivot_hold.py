"""The RCM held in pivot mode: the joint trim integrates a standing offset out of the references
(bounded), and the guard slows the pivot setpoint as the shaft strays from the RCM, then holds it
once per excursion, with its reason."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pneuma.robot.control.pivot import PivotServo
from pneuma.robot.control.pivot_trim import PivotTrim
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.params import NOMINAL

DT = 1e-3
GAINS = NOMINAL.gains.arm
SAFETY = NOMINAL.safety


def test_the_trim_removes_a_standing_offset_on_the_trimmed_joints_only() -> None:
    """A plant that settles each joint 0.4 deg short of its reference (a gravity model's error
    over K_pp): after 3 s of trim at the declared rates the trimmed joints sit on the reference
    within 2 % of the offset; the untrimmed ones (rate 0) keep their offset."""
    trim = PivotTrim(NOMINAL, DT)
    q_ref = np.array(NOMINAL.pivot.nominal_joints_rad)
    offset = math.radians(0.4)
    q = q_ref - offset
    for _ in range(3000):
        q = trim.update(q_ref, q) - offset  # the plant: the trimmed reference, less its offset
    rates = np.asarray(GAINS.pivot_trim_rate_per_s)
    err = np.abs(q_ref - q)
    assert np.all(err[rates > 0] < 0.02 * offset), np.degrees(err)
    np.testing.assert_allclose(err[rates == 0], offset)


def test_the_trim_is_bounded_and_reset() -> None:
    """A joint held off its reference by 10 deg (a stop): its trim stops at pivot_trim_max_rad;
    taken (as pivot mode ends), every trim is back to zero. Not learning, it stays as it is."""
    trim = PivotTrim(NOMINAL, DT)
    q_ref = np.zeros(6)
    q = np.full(6, -math.radians(10.0))
    for _ in range(20000):
        trim.update(q_ref, q)
    assert np.max(np.abs(trim.trim_rad)) == pytest.approx(GAINS.pivot_trim_max_rad)
    held = trim.trim_rad.copy()
    trim.update(q_ref, q + 1.0, learning=False)
    np.testing.assert_array_equal(trim.trim_rad, held)
    np.testing.assert_array_equal(trim.take(), held)
    assert not trim.trim_rad.any() and not trim.active


def _moving_servo() -> PivotServo:
    s = PivotServo(pv.default_rcm(), np.array(NOMINAL.pivot.nominal_joints_rad), NOMINAL, DT)
    s.set_target([NOMINAL.pivot.yaw_range_rad[1], 0.0, NOMINAL.pivot.nominal_depth_m, 0.0])
    return s


def _yaw_after(s: PivotServo, ticks: int) -> float:
    for _ in range(ticks):
        s.step()
    return float(s.cmd[0])


def test_the_guard_slows_the_setpoint_as_the_shaft_strays_from_the_rcm() -> None:
    """Within the slowing bound the setpoint moves at its rate limit; halfway to the hold bound at
    the interpolated share; at the hold bound it stops, with a reason naming the error and the
    bound."""
    slow, hold, floor = SAFETY.rcm_slow_error_m, SAFETY.rcm_hold_error_m, SAFETY.rcm_slow_floor_1
    free, slowed = _moving_servo(), _moving_servo()
    for s in (free, slowed):
        _yaw_after(s, 300)  # up to speed
    assert free.guard(0.5 * slow) == ""
    assert slowed.guard(0.5 * (slow + hold)) == ""
    assert slowed.speed_1 == pytest.approx(1.0 - 0.5 * (1.0 - floor))
    y0_free, y0_slow = float(free.cmd[0]), float(slowed.cmd[0])
    moved_free = _yaw_after(free, 200) - y0_free
    moved_slow = _yaw_after(slowed, 200) - y0_slow
    assert moved_free > 0
    assert moved_slow < 0.75 * moved_free

    held = slowed.guard(1.25 * hold)
    assert f"{1e3 * 1.25 * hold:.1f} mm" in held and f"{1e3 * hold:.0f} mm" in held
    y_held = _yaw_after(slowed, 1000)
    assert abs(float(slowed.cmd_v[0])) < 1e-9  # decelerated to rest where it stopped
    assert _yaw_after(slowed, 200) == pytest.approx(y_held)


def test_the_guard_holds_once_per_excursion() -> None:
    """Over the hold bound the setpoint holds once: the operator may then move it again (slowly,
    to go back); it holds again only after the error was back under the slowing bound."""
    s = _moving_servo()
    hold, slow = SAFETY.rcm_hold_error_m, SAFETY.rcm_slow_error_m
    assert s.guard(1.1 * hold)
    s.set_target([0.0, 0.0, NOMINAL.pivot.nominal_depth_m, 0.0])
    assert s.guard(1.1 * hold) == ""
    assert s.speed_1 == pytest.approx(SAFETY.rcm_slow_floor_1)
    assert s.guard(0.5 * slow) == "" and s.speed_1 == 1.0
    assert s.guard(1.1 * hold)
