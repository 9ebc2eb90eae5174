"""The layers import only downwards: the model is pure, the plant never sees the controllers, the
robot's own layers never see the simulator or the console, and product files stay small."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROOTS = ("robot", "sim", "server", "web")
"""The folders that are the packages ``pneuma.<root>`` (setup.py)."""
GUARDED = ("model", "control", "runtime", "node", "client", "io", "rawio", "protocol")
"""The robot's layers (``pneuma.robot.<name>``, a package or a module) that run on the robot."""
FORBIDDEN = ("pneuma.sim", "pneuma.server")
MAX_LINES = 500


def _modules_after(import_line: str) -> set[str]:
    code = f"import sys; {import_line}; print('\\n'.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, f"{import_line} failed:\n{out.stderr[-2000:]}"
    return set(out.stdout.split())


def _under(names: set[str] | list[str], prefix: str) -> list[str]:
    return sorted(m for m in names if m == prefix or m.startswith(prefix + "."))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["pneuma", *parts])


def _files(root: Path) -> list[Path]:
    return [root.with_suffix(".py")] if root.with_suffix(".py").is_file() else sorted(root.rglob("*.py"))


def _imported_names(path: Path) -> list[tuple[int, str]]:
    """Every module an import statement in ``path`` names, wherever the statement is (module level,
    inside a function or a conditional), relative imports resolved; and string arguments of
    ``importlib.import_module`` / ``__import__`` calls."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = _module_name(path)
    if path.name != "__init__.py":
        package = package.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.append((node.lineno, mod))
            found += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            fn = node.func
            name = fn.attr if isinstance(fn, ast.Attribute) else fn.id if isinstance(fn, ast.Name) else ""
            if name in ("import_module", "__import__") and isinstance(node.args[0].value, str):
                found.append((node.lineno, node.args[0].value))
    return found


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


def test_the_simulator_never_imports_the_robots_control_or_runtime() -> None:
    """The simulator may use the robot's model and IO layers (it implements the IO interface), never
    its controllers, runtime or node: no import statement anywhere under sim/ names them."""
    banned = ("pneuma.robot.control", "pneuma.robot.runtime", "pneuma.robot.node")
    bad = [
        f"{path.relative_to(REPO)}:{line} imports {name}"
        for path in sorted((REPO / "sim").rglob("*.py"))
        for line, name in _imported_names(path)
        if any(name == b or name.startswith(b + ".") for b in banned)
    ]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("layer", GUARDED)
def test_robot_layers_load_nothing_from_the_simulator_or_the_server(layer: str) -> None:
    """Loading every module of the robot's layer ``pneuma.robot.<layer>`` brings nothing of
    ``pneuma.sim`` or ``pneuma.server`` into the process (the robot runs without either)."""
    modules = [_module_name(p) for p in _files(REPO / "robot" / layer)]
    assert modules, f"robot/{layer} has no modules"
    loaded = _modules_after("import " + ", ".join(modules))
    bad = [m for prefix in FORBIDDEN for m in _under(loaded, prefix)]
    assert not bad, f"loading pneuma.robot.{layer} loads {bad}"


@pytest.mark.parametrize("layer", GUARDED)
def test_robot_layers_have_no_import_of_the_simulator_or_the_server(layer: str) -> None:
    """No import statement in a source file of ``pneuma.robot.<layer>``, at module level or inside a
    function (where loading the module would not show it), names ``pneuma.sim`` or ``pneuma.server``."""
    bad = [
        f"{path.relative_to(REPO)}:{line} imports {name}"
        for path in _files(REPO / "robot" / layer)
        for line, name in _imported_names(path)
        if any(name == f or name.startswith(f + ".") for f in FORBIDDEN)
    ]
    assert not bad, "\n".join(bad)


def test_the_server_imports_no_robot_command_line_module() -> None:
    """The console is a library the command line drives, never the other way round: no import
    statement under server/ names ``pneuma.robot.cli`` (the CLI's helpers live in the CLI)."""
    bad = [
        f"{path.relative_to(REPO)}:{line} imports {name}"
        for path in sorted((REPO / "server").rglob("*.py"))
        for line, name in _imported_names(path)
        if name == "pneuma.robot.cli" or name.startswith("pneuma.robot.cli.")
    ]
    assert not bad, "\n".join(bad)


def test_no_product_file_is_over_500_lines() -> None:
    """Every Python file of the product (robot/, sim/, server/, web/) has at most 500 lines."""
    long = [
        f"{path.relative_to(REPO)}: {n} lines"
        for root in ROOTS
        for path in sorted((REPO / root).rglob("*.py"))
        if (n := len(path.read_text().splitlines())) > MAX_LINES
    ]
    assert not long, "\n".join(long)
