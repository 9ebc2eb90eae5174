"""The console's bridge: finds robots on Zenoh by liveliness and keeps a :class:`RobotLink` for each.

One Zenoh session for the whole console. Each robot found by its liveliness token (``pneuma/*/alive``)
gets a link (``robot/client/link.py``): its latest messages, its info, its commands, and the console's
commander token, declared while someone holds the robot's lease. One thread streams every link's
pivot target at ``STREAM_HZ``. Commands and the stream are signed with each robot's commander
credential, found by the bridge's :class:`CredentialRing`.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.client.link import STREAM_HZ, RobotLink
from pneuma.robot.node.auth import CredentialRing

__all__ = ["Bridge", "RobotLink"]


class Bridge:
    """Every robot the console can see, found and lost by liveliness."""

    def __init__(self, session: zenoh.Session, credentials: CredentialRing | None = None) -> None:
        """``credentials``: where each robot's commander credential is (default: ``PNEUMA_HOME``)."""
        self.session = session
        self.credentials = credentials or CredentialRing()
        self.links: dict[str, RobotLink] = {}
        self._lock = threading.Lock()
        self.commander_name = f"console-{socket.gethostname()}-{os.getpid()}"
        self.on_robot: list[Callable[[RobotLink], None]] = []
        """Called once when a robot is first seen (with its info fetched when it answers)."""
        self._stop = threading.Event()
        self._live: Any = None
        self._streamer = threading.Thread(target=self._stream_loop, name="pneuma-stream", daemon=True)

    def start(self) -> None:
        """Begin discovering robots (after the callbacks are attached) and streaming."""
        self._live = self.session.liveliness().declare_subscriber(
            P.ALIVE_WILDCARD, self._on_alive, history=True
        )
        self._streamer.start()

    def _on_alive(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        if len(parts) != 3:
            return
        robot_id = parts[1]
        if sample.kind == zenoh.SampleKind.DELETE:
            link = self.links.get(robot_id)
            if link is not None:
                link.online = False
                link.target = None
            return
        with self._lock:
            link = self.links.get(robot_id)
            new = link is None
            if link is None:
                link = RobotLink(self.session, robot_id, self.commander_name, self.credentials)
                self.links[robot_id] = link
            link.online = True
        # the info query must not run in Zenoh's callback thread
        threading.Thread(target=self._discovered, args=(link, new), daemon=True).start()

    def _discovered(self, link: RobotLink, new: bool) -> None:
        for _ in range(10):
            if link.fetch_info() is not None or self._stop.is_set():
                break
            time.sleep(0.5)
        if new:
            for cb in list(self.on_robot):
                cb(link)

    def get(self, robot_id: str) -> RobotLink | None:
        return self.links.get(robot_id)

    def wait_for(self, robot_id: str, timeout_s: float) -> RobotLink | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            link = self.links.get(robot_id)
            if link is not None and link.info is not None and link.state() is not None:
                return link
            time.sleep(0.05)
        return None

    def _stream_loop(self) -> None:
        period = 1.0 / STREAM_HZ
        next_due = time.monotonic()
        while not self._stop.is_set():
            for link in list(self.links.values()):
                with contextlib.suppress(zenoh.ZError):
                    link.stream_once()
            next_due = max(next_due + period, time.monotonic() - period)
            self._stop.wait(max(0.0, next_due - time.monotonic()))

    def close(self) -> None:
        self._stop.set()
        if self._streamer.is_alive():
            self._streamer.join(timeout=1.0)
        for link in self.links.values():
            link.close()
        if self._live is not None:
            with contextlib.suppress(zenoh.ZError):
                self._live.undeclare()
