"""The API against its own OpenAPI document: schemathesis, with its checks for server errors, status
codes, content types and response schemas, finds nothing. A short run (fuzzing, a few examples per
operation, a fixed seed) on a stack of its own, as an operator on the real robot's id (so commands
reach the robot and its refusals come back) and without a token."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import ROBOT, Stack, start_stack

CHECKS = "not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance"


@pytest.fixture(scope="module")
def own_stack() -> Iterator[Stack]:
    """A stack of its own: the run enables, stops and estops its robot."""
    with tempfile.TemporaryDirectory(prefix="pneuma-contract-") as d:
        s = start_stack(Path(d))
        try:
            yield s
        finally:
            s.server.stop()
            s.robot.stop()


@pytest.mark.parametrize(("who", "examples"), [("alice", 3), (None, 1)])
def test_schemathesis_finds_nothing(own_stack: Stack, tmp_path: Path, who: str | None, examples: int) -> None:
    exe = shutil.which("schemathesis")
    if exe is None:
        pytest.fail("schemathesis is missing: pip install -e '.[test]'", pytrace=False)
    config = tmp_path / "schemathesis.toml"
    config.write_text(f'[parameters]\n"path.robot_id" = "{ROBOT}"\n')
    auth = [] if who is None else ["-H", f"Authorization: Bearer {own_stack.tokens[who]}"]
    argv = [exe, "--config-file", str(config), "run", own_stack.url("/openapi.json"), "--checks", CHECKS]
    argv += [*auth, "-n", str(examples), "--seed", "1", "--phases", "fuzzing", "--request-timeout", "10"]
    out = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    summary = out.stdout[out.stdout.rfind("Test cases:") :]
    print(f"\n{who or 'no token'}: {summary.strip()}")
    assert out.returncode == 0, out.stdout[-6000:]
    assert " generated, " in summary and "failed" not in summary.split("Seed:")[0], summary
