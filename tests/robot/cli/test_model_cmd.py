"""Tests of ``pneuma model`` (pneuma.robot.cli.model_cmd), run as a real program."""

from __future__ import annotations

import io
import json
import math
import shutil
import subprocess

import numpy as np
import pytest
import yourdfpy
from pneuma.robot.model import pivot
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.urdf import ARM_JOINTS, FORCEPS_JOINTS

ACTUATED = ARM_JOINTS + FORCEPS_JOINTS


def test_console_script_is_installed_and_runs():
    """The `pneuma` console script is on PATH and `pneuma model` exits 0."""
    exe = shutil.which("pneuma")
    assert exe is not None, "the pneuma console script is not installed (pip install -e .)"
    proc = subprocess.run([exe, "model"], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "q0" in proc.stdout


def test_model_text_lists_joints_and_sources(pneuma):
    """`pneuma model` exits 0 and mentions every actuated joint, the default RCM and the parameter
    sources (e.g. the Table 2 inertias of seed 002)."""
    proc = pneuma("model")
    assert proc.returncode == 0, proc.stderr
    for name in ACTUATED:
        assert name in proc.stdout
    assert "seed 002 Table 2" in proc.stdout
    assert "default RCM" in proc.stdout
    assert proc.stderr == ""


def test_model_json(pneuma):
    """`pneuma model --json` is valid JSON: default_rcm_m is the model's default RCM (3 floats),
    pivot_limits has yaw/pitch/depth/roll as [min, max] equal to PivotParams, and every parameter
    record has a unit and a source."""
    proc = pneuma("model", "--json")
    assert proc.returncode == 0, proc.stderr
    model = json.loads(proc.stdout)
    rcm = model["default_rcm_m"]
    assert len(rcm) == 3 and all(isinstance(v, float) and math.isfinite(v) for v in rcm)
    np.testing.assert_allclose(rcm, pivot.default_rcm(), atol=1e-12)
    limits = model["pivot_limits"]
    pv = NOMINAL.pivot
    expected = {
        "yaw_rad": pv.yaw_range_rad,
        "pitch_rad": pv.pitch_range_rad,
        "depth_m": pv.depth_range_m,
        "roll_rad": pv.roll_range_rad,
    }
    for key, rng in expected.items():
        lo, hi = limits[key]
        assert lo < hi
        np.testing.assert_allclose([lo, hi], rng, rtol=1e-15)
    assert model["actuated_joints"] == list(ACTUATED)
    assert model["parameters"]
    assert all(p["unit"] and p["source"] for p in model["parameters"])


def test_model_urdf_writes_a_loadable_file(pneuma, tmp_path):
    """`pneuma model --urdf PATH` writes a URDF that yourdfpy loads, rooted at base, with the
    actuated joints in order."""
    path = tmp_path / "pneuma.urdf"
    proc = pneuma("model", "--urdf", str(path))
    assert proc.returncode == 0, proc.stderr
    assert path.is_file()
    urdf = yourdfpy.URDF.load(io.StringIO(path.read_text()), load_meshes=False)
    assert urdf.base_link == "base"
    assert list(urdf.actuated_joint_names) == list(ACTUATED)
    assert "tool_tip" in urdf.link_map


@pytest.mark.parametrize("args", [(), ("nonsense",), ("model", "--bogus")])
def test_bad_command_line_is_a_usage_error(pneuma, args):
    """No subcommand, an unknown one or an unknown option: exit 2 with usage, no traceback."""
    proc = pneuma(*args)
    assert proc.returncode == 2
    assert "usage" in proc.stderr
    assert "Traceback" not in proc.stderr
