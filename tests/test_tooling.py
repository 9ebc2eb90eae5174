"""The codebase passes its own linters: ruff (lint and format) and mypy, as part of the suite."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["robot", "sim", "server", "web"]


def _run(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is a test dependency")
def test_ruff_lint_is_clean() -> None:
    """`ruff check` reports nothing on the project's code and tests."""
    r = _run("ruff", "check", *PACKAGES, "tests")
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is a test dependency")
def test_ruff_format_is_applied() -> None:
    """Every file is formatted as `ruff format` would write it."""
    r = _run("ruff", "format", "--check", *PACKAGES, "tests")
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_is_clean() -> None:
    """The type checker finds no errors in the packages."""
    r = _run(sys.executable, "-m", "mypy", *PACKAGES)
    assert r.returncode == 0, r.stdout + r.stderr
