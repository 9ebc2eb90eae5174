"""The master's passivity guard: silent on a passive channel, taking out what an active one
generates, and lowering the displayed gain (once reported) only when that is not enough."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pneuma.robot.control.passivity import PassivityGuard
from pneuma.robot.model.params import NOMINAL

DT = 1e-3
H = NOMINAL.haptics
K_N_PER_M = 4000.0
"""A rendered spring: 4 N/mm on the handle."""


def _squeezes(
    lag_s: float, seconds: float, amplitude_m: float = 1e-3, freq_hz: float = 2.0
) -> tuple[PassivityGuard, float]:
    """The handle squeezed at ``freq_hz`` about 3 mm against a rendered spring whose force comes
    ``lag_s`` late (the force the bellows shows is the reference the guard leaves, one tick late).
    Returns the guard and the energy the handle gave the hand (J, positive: the channel made it)."""
    guard = PassivityGuard(NOMINAL, DT)
    f_prev, given = 0.0, 0.0
    x_prev = None
    for k in range(round(seconds / DT)):
        t = k * DT
        x = 3e-3 + amplitude_m * math.sin(2 * math.pi * freq_hz * t)
        x_late = 3e-3 + amplitude_m * math.sin(2 * math.pi * freq_hz * (t - lag_s))
        f = guard.limit(K_N_PER_M * x_late, f_prev, x)
        if x_prev is not None:
            given -= f_prev * (x - x_prev)
        f_prev, x_prev = f, x
    return guard, given


def test_a_passive_channel_keeps_its_gain() -> None:
    """The spring rendered without lag, squeezed 0.5 mm each way at 1 Hz (the handle's travel on
    the jig at beta = 12 is about 1 mm): the guard never lowers the gain nor reports, and takes out
    less than a quarter of the energy the squeezes cycle through the spring (its observer forgets
    stored energy at observer_leak_per_s, so some of the spring's return is taken as generated)."""
    guard, given = _squeezes(lag_s=0.0, seconds=5.0, amplitude_m=0.5e-3, freq_hz=1.0)
    cycled_j = 5 * 0.5 * K_N_PER_M * ((3.5e-3) ** 2 - (2.5e-3) ** 2)  # 5 squeezes, 2.5 to 3.5 mm
    assert guard.dissipated_j < 0.25 * cycled_j
    assert guard.gain_1 == 1.0 and not guard.lowered and guard.take_notice() == ""
    assert given <= 1e-4


def test_an_active_channel_gives_the_hand_almost_nothing() -> None:
    """Rendered 40 ms late (the lag that makes seed 001's loop oscillate) the channel would give
    the hand energy every cycle; the controller takes it out: what it gives is a small fraction
    of what it would have, and the dissipated energy accounts for the rest."""
    _, free = _squeezes_unguarded(lag_s=0.04, seconds=5.0)
    guard, given = _squeezes(lag_s=0.04, seconds=5.0)
    assert free > 0.0
    assert given < 0.05 * free
    assert guard.dissipated_j > 0.5 * free


def _squeezes_unguarded(lag_s: float, seconds: float) -> tuple[None, float]:
    given, x_prev, f_prev = 0.0, None, 0.0
    for k in range(round(seconds / DT)):
        t = k * DT
        x = 3e-3 + 1e-3 * math.sin(2 * math.pi * 2.0 * t)
        f = K_N_PER_M * (3e-3 + 1e-3 * math.sin(2 * math.pi * 2.0 * (t - lag_s)))
        if x_prev is not None:
            given -= f_prev * (x - x_prev)
        f_prev, x_prev = f, x
    return None, given


def test_the_gain_is_lowered_once_reported_and_restored_when_quiet() -> None:
    """A channel the controller must dissipate more than gain_power_max_w from: the displayed
    share falls (never below the floor), reported once with the power and the bound; once the
    channel is quiet it comes back to 1 at gain_recover_per_s."""
    guard, _ = _squeezes(lag_s=0.12, seconds=4.0, amplitude_m=3e-3)
    assert guard.lowered and H.gain_floor_1 <= guard.gain_1 < 0.9
    notice = guard.take_notice()
    assert "mW" in notice and f"{1e3 * H.gain_power_max_w:.0f} mW" in notice
    assert guard.take_notice() == ""
    low = guard.gain_1
    x = 3e-3
    quiet_s = H.gain_power_window_s * math.log(1e3 * guard.power_w / H.gain_power_max_w) + 1.0
    for _ in range(round(quiet_s / DT)):  # the hand holds still: the dissipated power decays
        guard.limit(1.0, 1.0, x)
    assert guard.gain_1 > low
    ticks_to_full = (1.0 - low) / (H.gain_recover_per_s * DT)
    for _ in range(round(ticks_to_full)):
        guard.limit(1.0, 1.0, x)
    assert guard.gain_1 == pytest.approx(1.0) and not guard.lowered


def test_the_force_reference_is_never_negative_nor_raised() -> None:
    rng = np.random.default_rng(0)
    guard = PassivityGuard(NOMINAL, DT)
    for _ in range(5000):
        ref = float(rng.uniform(0.0, 20.0))
        out = guard.limit(ref, float(rng.uniform(0.0, 20.0)), float(rng.uniform(0.0, 6e-3)))
        assert 0.0 <= out <= ref
