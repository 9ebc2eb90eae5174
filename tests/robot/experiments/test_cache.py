"""The identification cache (robot/experiments/cache.py): a result is computed once per key and
version of the code, kept across processes, and never read stale or broken."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pneuma.robot.experiments import cache


def counted(value: dict) -> tuple[list[int], object]:
    calls: list[int] = []

    def compute() -> dict:
        calls.append(1)
        return value

    return calls, compute


def test_computed_once_then_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PNEUMA_CACHE", str(tmp_path))
    calls, compute = counted({"a": [0.1, 1e-300], "b": 3})
    first = cache.cached("k", "seed0", compute, dict, dict)
    again = cache.cached("k", "seed0", compute, dict, dict)
    assert first == again == {"a": [0.1, 1e-300], "b": 3}  # floats exactly, through JSON
    assert len(calls) == 1
    other = cache.cached("k", "seed1", compute, dict, dict)
    assert other == first and len(calls) == 2  # another key is another entry


def test_a_code_change_is_a_new_entry(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PNEUMA_CACHE", str(tmp_path))
    calls, compute = counted({"x": 1})
    cache.cached("k", "seed0", compute, dict, dict)
    monkeypatch.setattr(cache, "code_fingerprint", lambda: "0123456789abcdef")
    cache.cached("k", "seed0", compute, dict, dict)
    assert len(calls) == 2
    assert len(list((tmp_path / "k").glob("seed0-*.json"))) == 2


def test_the_fingerprint_covers_the_plant_and_the_controllers() -> None:
    # run in a fresh interpreter: the digest of the files as they are
    code = "from pneuma.robot.experiments.cache import code_fingerprint as f; print(f())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == cache.code_fingerprint()
    assert {"sim", "robot/control", "robot/model", "robot/runtime"} <= set(cache.SOURCES)


def test_a_broken_entry_is_computed_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PNEUMA_CACHE", str(tmp_path))
    calls, compute = counted({"x": 1})
    cache.cached("k", "seed0", compute, dict, dict)
    (entry,) = (tmp_path / "k").glob("seed0-*.json")
    entry.write_text('{"x": ')  # truncated
    assert cache.cached("k", "seed0", compute, dict, dict) == {"x": 1}
    assert len(calls) == 2
    assert json.loads(entry.read_text()) == {"x": 1}  # and written whole again


def test_off_computes_every_time(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PNEUMA_CACHE", "off")
    calls, compute = counted({"x": 1})
    cache.cached("k", "seed0", compute, dict, dict)
    cache.cached("k", "seed0", compute, dict, dict)
    assert len(calls) == 2


def test_an_identified_friction_round_trips_exactly(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from dataclasses import asdict

    from pneuma.robot.control.forceps import ForcepsFriction
    from pneuma.robot.experiments.forceps import _friction_from

    C, D = (1.1e-3, 0.3e-3, 0.30000000000000004e-3), (9e-3, 5e-3, 5.1e-3)
    f = ForcepsFriction(C, D, 0.123, (1.5, 1.2, 1.0))
    monkeypatch.setenv("PNEUMA_CACHE", str(tmp_path))
    cache.cached("f", "s", lambda: f, asdict, _friction_from)
    back = cache.cached("f", "s", lambda: pytest.fail("computed again"), asdict, _friction_from)
    assert back == f and isinstance(back.D_nm, tuple)
