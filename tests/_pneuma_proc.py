"""A real ``pneuma`` process for the tests that run several (routers, robots, consoles, recorders):
its merged stdout and stderr read line by line on a thread, waited on by a word, stopped cleanly."""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time
from collections.abc import Sequence

READY_TIMEOUT_S = 60.0
"""A process starts within this on a loaded 2-core host (several seconds each, more under load)."""
PNEUMA = [sys.executable, "-m", "pneuma.robot.cli.main"]


class Proc:
    """A ``pneuma`` process (behind ``prefix``, e.g. ``ip netns exec NS``) whose output lines are kept."""

    def __init__(self, argv: list[str], env: dict[str, str], prefix: Sequence[str] = ()) -> None:
        self.proc = subprocess.Popen(
            [*prefix, *PNEUMA, *argv], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def wait_for(self, word: str, timeout: float = READY_TIMEOUT_S) -> str:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            assert left > 0, f"no {word!r} line within {timeout} s: {self.seen}"
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                continue
            assert line is not None, f"exited ({self.proc.poll()}) before {word!r}: {self.seen}"
            self.seen.append(line)
            if word in line:
                return line

    def output(self, timeout: float = READY_TIMEOUT_S) -> str:
        """Everything it printed, once it has exited."""
        self.proc.wait(timeout)
        while (line := self.lines.get(timeout=5)) is not None:
            self.seen.append(line)
        return "\n".join(self.seen)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
