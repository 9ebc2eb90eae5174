"""Helpers for the command-line tests: run the real ``pneuma`` program in a subprocess."""

from __future__ import annotations

import subprocess
import sys

import pytest


def run_module(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """``python -m pneuma.robot.cli.main ARGS`` with the interpreter running the tests."""
    return subprocess.run(
        [sys.executable, "-m", "pneuma.robot.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


@pytest.fixture
def pneuma():
    """Run ``pneuma ARGS`` (as ``python -m``), returning the completed process."""
    return run_module
