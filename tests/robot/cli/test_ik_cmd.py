"""Tests of ``pneuma ik`` (pneuma.robot.cli.ik_cmd), run as a real program."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pneuma.robot.model import pivot

RCM = [repr(float(v)) for v in pivot.default_rcm()]
PIVOT = ["0.1", "-0.1", "0.1", "0.2"]


def shaft_direction(yaw: float, pitch: float) -> np.ndarray:
    """Rz(yaw) Rx(pitch) [0 1 0]': the shaft direction of eq. (14)-(15) (roll turns about it)."""
    return np.array([-math.sin(yaw) * math.cos(pitch), math.cos(yaw) * math.cos(pitch), math.sin(pitch)])


def test_ik_json_reachable(pneuma):
    """`pneuma ik --rcm <default> --pivot 0.1 -0.1 0.1 0.2 --json` exits 0 with 6 joints, a tip at
    rcm + depth * shaft direction, residual < 1 um and reachable true."""
    proc = pneuma("ik", "--rcm", *RCM, "--pivot", *PIVOT, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert len(out["joints"]) == 6 and all(isinstance(v, float) for v in out["joints"])
    assert out["reachable"] is True
    assert out["residual_m"] < 1e-6
    assert "reason" not in out
    yaw, pitch, depth, _ = (float(v) for v in PIVOT)
    expected_tip = np.array([float(v) for v in RCM]) + depth * shaft_direction(yaw, pitch)
    np.testing.assert_allclose(out["tip_position_m"], expected_tip, atol=1e-12)


def test_ik_text_output(pneuma):
    """Without --json the joints are printed one per line, in rad and deg, with the tip."""
    proc = pneuma("ik", "--rcm", *RCM, "--pivot", *PIVOT)
    assert proc.returncode == 0, proc.stderr
    for name in ("q0", "q1", "q2", "q3", "q4", "q5"):
        assert f"{name} = " in proc.stdout
    assert "tip = [" in proc.stdout


@pytest.mark.parametrize(
    ("rcm", "pivot_args", "word"),
    [
        (RCM, ["0.1", "-0.1", "0.01", "0.2"], "depth"),
        (["3", "3", "3"], ["0.1", "-0.1", "0.1", "0.2"], "reach"),
        (RCM, ["1.0", "0", "0.1", "0"], "yaw"),
    ],
    ids=["too-shallow", "rcm-far-away", "yaw-beyond-limit"],
)
def test_ik_unreachable_exits_nonzero_with_reason(pneuma, rcm, pivot_args, word):
    """An unreachable request exits non-zero, says why on stderr (naming the limit or the reach),
    reports reachable false with the reason in the JSON, and prints no traceback."""
    proc = pneuma("ik", "--rcm", *rcm, "--pivot", *pivot_args, "--json")
    assert proc.returncode != 0
    assert word in proc.stderr
    assert "unreachable" in proc.stderr
    assert "Traceback" not in proc.stderr
    out = json.loads(proc.stdout)
    assert out["reachable"] is False
    assert word in out["reason"]


@pytest.mark.parametrize(
    "args",
    [
        ["--rcm", "abc", "0", "0", "--pivot", *PIVOT],
        ["--rcm", *RCM, "--pivot", "nan", "0", "0.1", "0"],
        ["--rcm", *RCM, "--pivot", "0", "inf", "0.1", "0"],
        ["--rcm", "-inf", "0", "0", "--pivot", *PIVOT],
        ["--rcm", *RCM, "--pivot", "0.1", "-0.1", "0.1"],
        ["--rcm", "0", "0", "--pivot", *PIVOT],
        ["--pivot", *PIVOT],
        ["--rcm", *RCM],
    ],
    ids=["abc", "nan", "inf", "-inf", "pivot-3-values", "rcm-2-values", "no-rcm", "no-pivot"],
)
def test_ik_malformed_numbers_are_usage_errors(pneuma, args):
    """Malformed or missing numbers exit 2 with a usage message on stderr and no traceback."""
    proc = pneuma("ik", *args)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "usage" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
