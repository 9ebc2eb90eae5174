"""Fixtures of the recording tests: one recording of a real robot (made once per test session) for
the replay and report tests, and a ``pneuma`` runner."""

from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from _rec_helpers import (
    ROBOT,
    command,
    deep_tx_config,
    free_endpoint,
    open_session,
    pneuma_cmd,
    robot_process,
)
from pneuma.robot.recording.writer import Recorder, RecordingSummary


@dataclass(frozen=True)
class RobotRecording:
    path: Path
    summary: RecordingSummary
    t_commands_s: float
    """When (s after the recording's start) the commands were sent, roughly."""


@pytest.fixture(scope="session")
def robot_recording(tmp_path_factory: pytest.TempPathFactory) -> RobotRecording:
    """A real robot (150 Hz publishing) recorded in process for about 3 s, with commands from
    ``test:alice`` (enable, ok) and ``test:bob`` (haptic_gain 1000, refused) in the middle."""
    d = tmp_path_factory.mktemp("recording")
    path = d / "robot.mcap"
    endpoint = free_endpoint()
    conf = deep_tx_config(d / "robot.json5", endpoint)  # so that a starved robot drops none on its way out
    with (
        robot_process("--zenoh-config", str(conf), endpoint=endpoint) as robot,
        open_session(robot.endpoint, stamped=True) as s,
    ):
        rec = Recorder().start(s, ROBOT, path, require_info=True)
        t0 = time.monotonic()
        time.sleep(1.2)
        t_cmd = time.monotonic() - t0
        assert command(s, "enable", who="test:alice")[0]
        assert not command(s, "haptic_gain", {"beta": 1000.0}, who="test:bob")[0]
        time.sleep(1.8)
        summary = rec.stop()
    return RobotRecording(path, summary, t_cmd)


@pytest.fixture
def pneuma_run():
    """Run ``pneuma ARGS`` (as ``python -m``), returning the completed process."""

    def run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(pneuma_cmd(*args), capture_output=True, text=True, timeout=timeout, check=False)

    return run
