"""The simulated IO board (``pneuma sim-device``) and its watchdog: with no valid valve command for
its watchdog time it holds (valves centred, dump valve closed, the chambers keep their air), and it
vents only when a command asks for it. One real Zenoh session (no listening endpoint) carries the
valve commands to the board; the board is ticked by hand, one plant tick (1 ms) at a time."""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest
import zenoh
from pneuma.robot.io.signals import ARM_VALVES, SAFE_VOLTS
from pneuma.robot.rawio import RawValves, valves_key, volts_to_dac
from pneuma.sim.device import SimDevice
from pneuma.sim.layout import G_VENT

BOARD = "board1"
WATCHDOG_S = 0.2
SETTLE_TICKS = 1500
"""From the plant's reset state (mid pressure in every chamber) the arm settles on its trapped air."""


@pytest.fixture
def board() -> Iterator[tuple[SimDevice, zenoh.Session]]:
    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    session = zenoh.open(conf)
    device = SimDevice(session, BOARD, watchdog_s=WATCHDOG_S)
    try:
        yield device, session
    finally:
        device.close()
        session.close()


def _send(device: SimDevice, session: zenoh.Session, seq: int, vent: bool) -> None:
    """Every valve centred, the dump valve as given; returns once the board holds the command."""
    session.put(valves_key(BOARD), RawValves(seq=seq, dac=volts_to_dac(SAFE_VOLTS), vent=vent).to_json())
    deadline = time.monotonic() + 5.0
    while device._cmd is None or device._cmd.seq != seq:
        assert time.monotonic() < deadline, "the board never received the valve command"
        time.sleep(0.001)


def _tick(device: SimDevice, n: int) -> None:
    for _ in range(n):
        device.tick()


def _command(device: SimDevice, session: zenoh.Session, n: int, vent: bool) -> None:
    """``n`` ticks with a fresh command before each, as a robot that keeps up sends them."""
    for seq in range(n):
        _send(device, session, seq, vent)
        device.tick()


def _arm_gauge_pa(device: SimDevice) -> np.ndarray:
    atm = device.plant.params.pneumatics.air.atmosphere_pa
    return device.plant.truth().pressure_pa[ARM_VALVES] - atm


def test_a_stalled_robot_leaves_the_arm_where_it_is(board: tuple[SimDevice, zenoh.Session]) -> None:
    """A robot process that stops commanding (after holding with the dump valve closed) trips the
    board's watchdog once; the board then holds: dump valve closed, the arm's chambers keep their air
    and no joint moves more than 0.05 deg in the next 0.5 s (vented, the arm droops by degrees)."""
    device, session = board
    _tick(device, SETTLE_TICKS)
    _command(device, session, 20, vent=False)
    time.sleep(WATCHDOG_S * 1.5)  # the robot stalls
    q_before = device.plant.truth().arm_q_rad.copy()
    _tick(device, 500)
    assert device.watchdog_trips == 1
    assert device.plant.G[G_VENT] == 0.0
    assert np.all(_arm_gauge_pa(device) > 100e3), _arm_gauge_pa(device)
    moved_deg = np.degrees(np.abs(device.plant.truth().arm_q_rad - q_before))
    assert np.all(moved_deg < 0.05), moved_deg


def test_the_board_vents_only_when_told(board: tuple[SimDevice, zenoh.Session]) -> None:
    """Before any command the dump valve is closed; a command with ``vent: true`` vents every arm
    chamber to the atmosphere (within 1 kPa in 0.5 s) and the arm droops; when the commands stop the
    watchdog closes the dump valve again."""
    device, session = board
    _tick(device, SETTLE_TICKS)
    assert device.plant.G[G_VENT] == 0.0
    q_held = device.plant.truth().arm_q_rad.copy()
    _command(device, session, 500, vent=True)
    assert device.watchdog_trips == 0
    assert np.all(np.abs(_arm_gauge_pa(device)) < 1e3), _arm_gauge_pa(device)
    assert np.max(np.degrees(np.abs(device.plant.truth().arm_q_rad - q_held))) > 0.5
    time.sleep(WATCHDOG_S * 1.5)
    device.tick()
    assert device.watchdog_trips == 1
    assert device.plant.G[G_VENT] == 0.0
