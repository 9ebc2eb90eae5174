"""The layers import only downwards: the model is pure, the plant never sees the controllers."""

from __future__ import annotations

import subprocess
import sys

import pytest


def _modules_after(import_line: str) -> set[str]:
    code = f"import sys; {import_line}; print('\\n'.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


@pytest.mark.parametrize("module", ["arm", "pivot", "forceps", "grasper", "urdf", "params"])
def test_model_imports_no_middleware_or_viewer(module: str) -> None:
    """The kinematic model is pure numerics: no Zenoh, viser or FastAPI come with it."""
    loaded = _modules_after(f"import pneuma.robot.model.{module}")
    for banned in ("zenoh", "viser", "fastapi", "numba", "pneuma.sim", "pneuma.robot.control"):
        assert not any(m == banned or m.startswith(banned + ".") for m in loaded), banned


def test_plant_never_imports_the_controllers() -> None:
    """The plant sees valve commands and produces sensor readings, as hardware does."""
    loaded = _modules_after("import pneuma.sim.plant, pneuma.sim.bench")
    assert not any(m.startswith("pneuma.robot.control") for m in loaded)
    assert not any(m.startswith(("zenoh", "viser", "fastapi")) for m in loaded)
