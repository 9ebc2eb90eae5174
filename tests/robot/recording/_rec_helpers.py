"""Helpers for the recording tests: a real ``pneuma robot`` on a free loopback port, ``pneuma``
processes, client sessions, commands."""

from __future__ import annotations

import contextlib
import json
import queue
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.node.auth import Signer
from pneuma.robot.node.config import client_config
from pneuma.robot.node.credential import CredentialError, default_path, load
from pneuma.robot.recording.writer import timestamping

READY_TIMEOUT_S = 20.0
ROBOT = "arm1"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


DEEP_TX_QUEUE = """{{
  mode: "peer",
  listen: {{ endpoints: ["{endpoint}"] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{ link: {{ tx: {{ queue: {{ size: {{ data: 16 }} }} }} }} }},
}}
"""
"""The robot's default configuration with a deeper transmit queue (16 batches, not 2). With the
default, a robot process starved of CPU for tens of ms (a loaded 2-CPU host) drops a burst of
messages on its way out, before any subscriber sees them: a witness subscriber misses the same
numbers. That is the robot's transport, not the recorder, which this test is about."""


def deep_tx_config(path: Path, endpoint: str) -> Path:
    """Write the robot's configuration with DEEP_TX_QUEUE, listening on ``endpoint``."""
    path.write_text(DEEP_TX_QUEUE.format(endpoint=endpoint))
    return path


def pneuma_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "pneuma.robot.cli.main", *args]


class Lines:
    """A process's stdout lines, read in a thread."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.q: queue.Queue[str | None] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, args=(proc,), daemon=True).start()

    def _pump(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self.q.put(line)
        self.q.put(None)

    def wait_for(self, word: str, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {word!r} line within {timeout} s; stdout: {self.seen}")
            try:
                line = self.q.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                raise AssertionError(f"the process exited before {word!r}; stdout: {self.seen}")
            self.seen.append(line)
            if word in line:
                return line


def stop_process(proc: subprocess.Popen[Any]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


@dataclass
class Robot:
    proc: subprocess.Popen[str]
    endpoint: str


@contextlib.contextmanager
def running(args: list[str], ready: str = "ready") -> Iterator[tuple[subprocess.Popen[str], Lines]]:
    """A ``pneuma`` process, once it has printed its ``ready`` line; terminated afterwards."""
    with tempfile.TemporaryFile(mode="w+") as err:
        proc = subprocess.Popen(pneuma_cmd(*args), stdout=subprocess.PIPE, stderr=err, text=True)
        lines = Lines(proc)
        try:
            try:
                lines.wait_for(ready, READY_TIMEOUT_S)
            except AssertionError as exc:
                err.seek(0)
                raise AssertionError(f"{exc}\nstderr:\n{err.read()[-3000:]}") from None
            yield proc, lines
        finally:
            stop_process(proc)


@contextlib.contextmanager
def robot_process(*extra: str, endpoint: str | None = None) -> Iterator[Robot]:
    endpoint = endpoint or free_endpoint()
    with running(["robot", "--listen", endpoint, *extra]) as (proc, _):
        yield Robot(proc, endpoint)


@contextlib.contextmanager
def open_session(endpoint: str, stamped: bool = False) -> Iterator[zenoh.Session]:
    conf = client_config(endpoint)
    s = zenoh.open(timestamping(conf) if stamped else conf)
    try:
        yield s
    finally:
        s.close()


def command(
    s: zenoh.Session,
    verb: str,
    payload: dict[str, Any] | None = None,
    who: str | None = None,
    robot: str = ROBOT,
) -> tuple[bool, dict[str, Any]]:
    """One command query, signed as ``who`` with the commander credential the robot keeps under
    this PNEUMA_HOME (unsigned if there is none, as for a replay): (ok, the reply as a dict)."""
    key = P.key(robot, P.CMD, verb)
    body = json.dumps(payload or {}).encode()
    try:
        attachment = Signer(load(default_path(robot), robot), "test").attachment(key, body, sender=who)
    except CredentialError:
        attachment = None
    replies = list(s.get(key, payload=body, attachment=attachment, timeout=3.0))
    assert len(replies) == 1, f"{verb}: {len(replies)} replies"
    r = replies[0]
    sample = r.ok if r.ok is not None else r.err
    assert sample is not None
    return r.ok is not None, json.loads(sample.payload.to_bytes())
