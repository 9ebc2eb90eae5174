"""The command line is one package: every subcommand is a module of ``pneuma.robot.cli``, what two of
them share comes from ``common.py``, and building the parser (what every ``pneuma ...`` does first)
loads no product code beyond the robot's model: ``pneuma model`` and ``pneuma --help`` stay fast."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pneuma.robot.cli
from pneuma.robot.cli.common import ENDPOINT_TEXT
from pneuma.robot.cli.main import SUBCOMMANDS

CLI_DIR = Path(pneuma.robot.cli.__file__).parent


def test_every_subcommand_lives_in_the_cli_package() -> None:
    for name, (module, _) in SUBCOMMANDS.items():
        assert module.startswith("pneuma.robot.cli.") and module.endswith("_cmd"), (name, module)
        assert (CLI_DIR / f"{module.rsplit('.', 1)[1]}.py").is_file(), (name, module)


SHARED = ("pneuma.robot.cli.common", "pneuma.robot.cli.stack")
"""The subcommands' shared helpers: the options and checks, and the child processes they start."""


def test_no_subcommand_imports_another_subcommands_module() -> None:
    for path in sorted(CLI_DIR.glob("*_cmd.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = (
                [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else []
            )
            for name in names:
                assert not name.startswith("pneuma.robot.cli.") or name in SHARED, (
                    f"{path.name} imports {name}: shared helpers belong in pneuma.robot.cli.common"
                )


def test_building_the_parser_loads_no_server_sim_or_middleware() -> None:
    code = (
        "import sys; from pneuma.robot.cli.main import build_parser; build_parser(); "
        "print('\\n'.join(sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(out.stdout.split())
    assert "pneuma.robot.cli.up_cmd" in loaded  # every subcommand's options were built
    for banned in ("pneuma.server", "pneuma.sim", "zenoh", "viser", "fastapi", "numba", "urllib.request"):
        assert not any(m == banned or m.startswith(banned + ".") for m in loaded), banned


def test_help_texts_name_the_endpoint_the_sessions_use() -> None:
    from pneuma.robot.node.config import DEFAULT_ENDPOINT

    assert ENDPOINT_TEXT == DEFAULT_ENDPOINT
