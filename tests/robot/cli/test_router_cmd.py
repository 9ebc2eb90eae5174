"""``pneuma certs``, ``pneuma router --certs`` and ``--router EP --certs DIR`` as a user runs them: real
processes on a free loopback port. The router's banner says what engine runs; a robot joins it over
mutual TLS with its certificate; the Python client commands it through the router with a script's
certificate and sees its state; ``pneuma record`` with the monitor's certificate records it."""

from __future__ import annotations

import os
import socket
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from _pneuma_proc import PNEUMA, Proc
from pneuma.robot.client import connect
from pneuma.robot.recording.reader import read_recording

"""Generous: a robot process starts in 2-5 s, in 15-40 s on this loaded shared host."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path, dict[str, str]]]:
    """Certificates, a router and the robot arm1 behind it: (router endpoint, certs dir, env); one
    for the module (each process takes seconds to start on a loaded host)."""
    tmp_path = tmp_path_factory.mktemp("site")
    env = dict(os.environ, PNEUMA_HOME=str(tmp_path / "home"), PYTHONUNBUFFERED="1")
    certs = tmp_path / "certs"
    made = subprocess.run(
        [*PNEUMA, "certs", "--out", str(certs), "--robot", "arm1", "--script", "lab"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert made.returncode == 0, made.stderr
    assert {p.name for p in certs.glob("*.pem")} == {
        "ca.pem", "router.pem", "console.pem", "monitor.pem", "robot-arm1.pem", "script-lab.pem",
    }  # fmt: skip
    assert all((p.stat().st_mode & 0o077) == 0 for p in certs.glob("*.key")), "keys readable by others"
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    procs: list[Proc] = []
    try:
        router = Proc(["router", "--listen", endpoint, "--certs", str(certs)], env)
        procs.append(router)
        banner = router.wait_for(": ready")
        assert "router-mode session of Zenoh's Python binding" in banner, banner
        assert f"listening on {endpoint.replace('tcp/', 'tls/')}" in banner, banner
        assert "access control: console, monitor, robot-arm1, script-lab" in banner, banner
        robot = Proc(
            [
                "robot",
                "--id",
                "arm1",
                "--router",
                endpoint,
                "--certs",
                str(certs),
                "--servo-timeout-ms",
                "250",
            ],
            env,
        )
        procs.append(robot)
        assert "tls as robot-arm1" in robot.wait_for(": ready")
        yield endpoint, certs, env
    finally:
        for p in reversed(procs):
            p.stop()


def test_the_client_commands_a_robot_through_the_router_and_sees_its_state(
    site: tuple[str, Path, dict[str, str]], monkeypatch: pytest.MonkeyPatch
) -> None:
    endpoint, certs, env = site
    monkeypatch.setenv("PNEUMA_HOME", env["PNEUMA_HOME"])  # the robot's commander credential
    with connect(router=endpoint, certs=certs, name="lab", robot_id="arm1") as arm:
        first = arm.view().operating_state
        assert first is not None and first.commanders == []
        arm.take_control()
        arm.enable()
        seen = arm.view()
        assert seen.operating_state is not None and seen.operating_state.state.value == "ENABLED"
        assert seen.operating_state.commanders == ["lab"] and seen.arm_js is not None


def test_a_monitor_certificate_records_through_the_router(
    site: tuple[str, Path, dict[str, str]], tmp_path: Path
) -> None:
    endpoint, certs, env = site
    out = tmp_path / "arm1.mcap"
    rec = subprocess.run(
        [
            *PNEUMA,
            "record",
            "--out",
            str(out),
            "--duration",
            "1",
            "--router",
            endpoint,
            "--certs",
            str(certs),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert rec.returncode == 0, rec.stdout + rec.stderr
    recording = read_recording(out)
    assert recording.info is not None and recording.info.robot_id == "arm1"  # its info query passed
    assert len(recording.topics.get("pneuma/arm1/arm/measured_js", [])) > 50, list(recording.topics)


def test_a_command_without_a_certificate_named_is_refused_naming_the_file(tmp_path: Path) -> None:
    empty = tmp_path / "certs"
    empty.mkdir()
    out = subprocess.run(
        [*PNEUMA, "robot", "--router", "tcp/127.0.0.1:1", "--certs", str(empty)],
        capture_output=True,
        text=True,
        env=dict(os.environ, PNEUMA_HOME=str(tmp_path / "home")),
        timeout=60,
    )
    assert out.returncode == 1 and "no ca.pem, robot-arm1.pem, robot-arm1.key" in out.stderr, out.stderr


def test_the_console_bridges_the_robot_through_the_router(
    site: tuple[str, Path, dict[str, str]], monkeypatch: pytest.MonkeyPatch
) -> None:
    from pneuma.robot.cli.stack import start_console

    endpoint, certs, env = site
    monkeypatch.setenv("PNEUMA_HOME", env["PNEUMA_HOME"])  # its tokens, the robot's credential
    stack = start_console(
        endpoint, _free_port(), "arm1", network=["--router", endpoint, "--certs", str(certs)]
    )
    try:  # ready means: the console lists arm1 online and serves its monitor page
        server = next(c for c in stack.children if c.name == "server")
        assert server.proc.poll() is None
    finally:
        stack.stop()


def test_up_with_several_robots_names_them_and_refuses_an_id(tmp_path: Path) -> None:
    out = subprocess.run(
        [*PNEUMA, "up", "--robots", "3", "--id", "left"],
        capture_output=True,
        text=True,
        env=dict(os.environ, PNEUMA_HOME=str(tmp_path / "home")),
        timeout=60,
    )
    assert out.returncode == 1 and "names them arm1..arm3: drop --id" in out.stderr, out.stderr
