"""The console's recordings: one per robot, each with its owner, within the caps of
:data:`~pneuma.server.access.limits.RECORDING`.

Starting needs the operator role (not the lease: a recording moves nothing) and the free space for a
recording at its size cap; stopping needs to be the operator who started it or the robot's lease
holder. A recording that reaches its size or duration cap is stopped by :meth:`Recordings.enforce`
(called by the console's ticker), and its status says why. Monitors see a recording's name, never
where the server keeps it.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.server.access.audit import AuditLog
from pneuma.server.access.limits import RECORDING, RecordingLimits
from pneuma.server.access.tokens import Identity


class RecordingRefusedError(Exception):
    """A refused start or stop: ``kind`` is conflict, forbidden or storage (the API's 409, 403, 507)."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(detail)
        self.kind = kind
        self.detail = detail


@dataclass
class _Running:
    recorder: Any
    path: Path
    owner: str
    since: float


class Recordings:
    def __init__(
        self,
        session: zenoh.Session,
        directory: Path,
        audit: AuditLog,
        clock: Callable[[], float] = time.monotonic,
        limits: RecordingLimits = RECORDING,
    ) -> None:
        self.session = session
        self.directory = directory
        self.audit = audit
        self.clock = clock
        self.limits = limits
        self._running: dict[str, _Running] = {}
        self._last: dict[str, P.RecordingStatus] = {}
        self._lock = threading.Lock()

    # -------------------------------------------------------------------------------- status
    def status(self, robot_id: str, who: Identity | None = None) -> P.RecordingStatus:
        """What ``who`` may see of the robot's recording: the path only for an operator."""
        with self._lock:
            run = self._running.get(robot_id)
            if run is None:
                st = self._last.get(robot_id, P.RecordingStatus(recording=False))
            else:
                st = P.RecordingStatus(
                    recording=True,
                    name=run.path.name,
                    path=str(run.path),
                    started_by=run.owner,
                    messages=sum(run.recorder.counts().values()),
                    seconds=self.clock() - run.since,
                    bytes=_size(run.path),
                )
        if who is None or not who.can_command:
            st = st.model_copy(update={"path": None})
        return st

    # ------------------------------------------------------------------------------ start/stop
    def start(self, who: Identity, robot_id: str, via: str) -> P.RecordingStatus:
        from pneuma.robot.recording.writer import Recorder, RecordingError

        with self._lock:
            run = self._running.get(robot_id)
            if run is not None:
                why = f"{robot_id} is already being recorded (to {run.path.name}, started by {run.owner})"
                raise self._refuse(who, robot_id, "record", via, "conflict", why)
            free = shutil.disk_usage(self.directory).free
            if free < self.limits.min_free_bytes:
                why = (
                    f"only {free / 1e9:.1f} GB free for recordings; a recording needs "
                    f"{self.limits.min_free_bytes / 1e9:.1f} GB (its "
                    f"{self.limits.max_bytes / 1e9:.1f} GB cap and room for the rest)"
                )
                raise self._refuse(who, robot_id, "record", via, "storage", why)
            path = self.directory / f"{robot_id}-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
            try:
                rec = Recorder().start(self.session, robot_id, path)
            except (RecordingError, OSError) as exc:
                raise self._refuse(
                    who, robot_id, "record", via, "conflict", f"cannot record: {exc}"
                ) from None
            self._running[robot_id] = _Running(rec, path, who.name, self.clock())
        self.audit.append(who.name, robot_id, "record", True, path.name, via=via)
        return self.status(robot_id, who)

    def stop(self, who: Identity, robot_id: str, via: str, holder: str | None) -> P.RecordingStatus:
        """Stop the robot's recording: ``who`` must have started it or hold the lease (``holder``)."""
        with self._lock:
            run = self._running.get(robot_id)
            if run is None:
                raise self._refuse(
                    who, robot_id, "record stop", via, "conflict", f"{robot_id} is not being recorded"
                )
            if who.name not in (run.owner, holder):
                why = (
                    f"{run.owner} started the recording of {robot_id}: only {run.owner} or the lease "
                    f"holder ({holder or 'no one now'}) may stop it"
                )
                raise self._refuse(who, robot_id, "record stop", via, "forbidden", why)
            st = self._finish(robot_id, f"stopped by {who.name}")
        self.audit.append(who.name, robot_id, "record stop", True, _summary(st), via=via)
        return st if who.can_command else st.model_copy(update={"path": None})

    def enforce(self) -> None:
        """Stop every recording past its size or duration cap (audited as the console's)."""
        now = self.clock()
        with self._lock:
            over = []
            for robot_id, run in self._running.items():
                size = _size(run.path)
                if size >= self.limits.max_bytes:
                    over.append((robot_id, f"size cap reached ({size} of {self.limits.max_bytes} bytes)"))
                elif now - run.since >= self.limits.max_duration_s:
                    over.append((robot_id, f"duration cap reached ({self.limits.max_duration_s:g} s)"))
                elif run.recorder.failed is not None:
                    over.append((robot_id, f"the recorder failed: {run.recorder.failed}"))
            done = [(rid, self._finish(rid, why)) for rid, why in over]
        for robot_id, st in done:
            self.audit.append("console", robot_id, "record stop", True, _summary(st), via="console")

    def _finish(self, robot_id: str, why: str) -> P.RecordingStatus:
        """Stop and forget the running recording (the lock held); its final status."""
        from pneuma.robot.recording.writer import RecordingError

        run = self._running.pop(robot_id)
        try:
            summary = run.recorder.stop()
            messages, seconds = summary.messages, summary.duration_s
        except RecordingError as exc:
            messages, seconds, why = None, None, f"{why}; {exc}"
        st = P.RecordingStatus(
            recording=False,
            name=run.path.name,
            path=str(run.path),
            started_by=run.owner,
            stopped_because=why,
            messages=messages,
            seconds=seconds,
            bytes=_size(run.path),
        )
        self._last[robot_id] = st
        return st

    def _refuse(
        self, who: Identity, robot_id: str, what: str, via: str, kind: str, why: str
    ) -> RecordingRefusedError:
        self.audit.append(who.name, robot_id, what, False, why, via=via)
        return RecordingRefusedError(kind, why)

    def close(self) -> None:
        with self._lock:
            for robot_id in list(self._running):
                self._finish(robot_id, "the console stopped")


def _size(path: Path) -> int | None:
    try:
        return path.stat().st_size
    except OSError:
        return None


def _summary(st: P.RecordingStatus) -> str:
    return f"{st.name}: {st.stopped_because}; {st.messages} messages, {st.bytes} bytes"
