"""A recording played back on Zenoh as if it were the robot.

The replay declares ``pneuma/<id>/alive``, answers ``info`` with the recorded
:class:`~pneuma.robot.protocol.RobotInfo` (``io`` set to ``"replay"``, as in every operating state it
plays), and publishes each recorded message on its key at its recorded time (log time, scaled by the
speed). It takes no commands: every ``cmd/*`` query gets an error Reply. It never publishes what was
sent *to* the robot (the pivot stream): a replay must not drive a robot.

``replay/control`` (:class:`~pneuma.robot.protocol.ReplayControl`) pauses, plays and seeks;
``replay/status`` (:class:`~pneuma.robot.protocol.ReplayStatus`) is published at ~5 Hz. Paused (and at
the end, where it stops unless it loops) the replay publishes the current frame again at that rate,
the latest message of every key but the one-shot ones (events, command log), so a console keeps
showing it and does not take the robot for gone. A seek publishes the frame at its target at once.
"""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import zenoh
from mcap.reader import McapReader
from mcap.records import Channel, Message, Schema
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.node.queries import answering
from pneuma.robot.recording import schema as S  # noqa: N812
from pneuma.robot.recording.reader import open_reader
from pneuma.robot.recording.writer import INFO_METADATA, RAW_ENCODING, RecordingError

STATUS_HZ = 5.0
FRAME_LOOKBACK_S = 2.0
"""How far before a seek target the frame is looked for (the slowest periodic key is ~2 Hz)."""
SPEED_RANGE = (0.01, 100.0)


def check_speed(speed: float) -> float:
    lo, hi = SPEED_RANGE
    if not lo <= speed <= hi:  # NaN fails too
        raise RecordingError(f"speed {speed:g} outside [{lo:g}, {hi:g}]")
    return speed


@dataclass
class _Out:
    """One recorded channel as the replay publishes it."""

    key: str
    suffix: str
    publisher: Any
    one_shot: bool


class Replay:
    """Plays ``path`` as robot ``robot_id`` (default: the recorded robot's id).

    Made, it has checked the file (:class:`RecordingError` if it is not a complete pneuma recording);
    ``start(session)`` declares everything and begins playing (or stays paused); ``close()`` ends."""

    def __init__(
        self,
        path: str | Path,
        robot_id: str | None = None,
        speed: float = 1.0,
        loop: bool = False,
        paused: bool = False,
    ) -> None:
        self.session: zenoh.Session | None = None
        self.path = Path(path)
        self.speed = check_speed(speed)
        self.loop = loop
        self.on_end: Callable[[], None] | None = None
        """Called (from the replay's thread) when playing reaches the end without looping."""
        self._file: IO[bytes]
        self._reader: McapReader
        self._file, self._reader = open_reader(self.path)
        try:
            self._open(robot_id)
        except BaseException:
            self._file.close()
            raise
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._paused = paused
        self._at_end = False
        self._anchor_ns = self.start_ns
        self._anchor_wall = time.monotonic()
        self._seek_gen = 0
        self._latest: dict[int, bytes] = {}
        """Per channel, the payload last published (the current frame)."""
        self._decl: list[Any] = []
        self._outs: dict[int, _Out] = {}
        self._status_pub: Any = None
        self._thread = threading.Thread(target=self._run, name="pneuma-replay", daemon=True)
        self.published = 0
        self.error: Exception | None = None
        """What stopped the replay's thread, if anything did."""

    def _open(self, robot_id: str | None) -> None:
        try:
            summary = self._reader.get_summary()
        except Exception:
            summary = None
        if summary is None or summary.statistics is None:
            raise RecordingError(
                f"{self.path}: no MCAP summary (its recorder did not stop cleanly?); "
                "`pneuma report` can still read what it holds"
            )
        self._summary = summary
        stats = summary.statistics
        self.start_ns = stats.message_start_time
        self.end_ns = max(stats.message_end_time, self.start_ns)
        self.messages = stats.message_count
        info = self._recorded_info()
        if info is None:
            raise RecordingError(
                f"{self.path}: no robot info in it (no {P.INFO} topic nor {INFO_METADATA} metadata): "
                "not a pneuma recording?"
            )
        self.source_id = info.robot_id
        try:
            self.id = P.check_robot_id(robot_id or info.robot_id)
        except ValueError as exc:
            raise RecordingError(str(exc)) from None
        self.info = info.model_copy(update={"io": "replay", "robot_id": self.id})

    def _recorded_info(self) -> P.RobotInfo | None:
        texts = [
            m.data
            for _, ch, m in self._reader.iter_messages(
                topics=[c.topic for c in self._summary.channels.values() if c.topic.endswith("/" + P.INFO)]
            )
        ]
        for md in self._reader.iter_metadata():
            if md.name == INFO_METADATA:
                texts.append(md.metadata.get("json", "").encode())
        for text in texts:
            with contextlib.suppress(P.ProtocolError):
                return P.decode(P.RobotInfo, text)
        return None

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9

    # ------------------------------------------------------------------------------------ start
    def start(self, session: zenoh.Session) -> Replay:
        """Declare the robot's keys on ``session`` and begin. :class:`RecordingError` if a robot with
        this id is already on the network (the replay would speak over it)."""
        self.session = session
        alive = P.key(self.id, P.ALIVE)
        for reply in session.liveliness().get(alive, timeout=0.5):
            if reply.ok is not None:
                raise RecordingError(
                    f"a robot {self.id!r} is already on this Zenoh network: replay under another id (--id)"
                )
        prefix = f"{P.PREFIX}/{self.source_id}/"
        for ch in self._summary.channels.values():
            if not ch.topic.startswith(prefix) or ch.message_encoding == RAW_ENCODING:
                continue
            suffix = ch.topic[len(prefix) :]
            if suffix in S.INBOUND or suffix == P.INFO or suffix.startswith("replay/"):
                continue
            key = P.key(self.id, suffix)
            enc = ch.metadata.get("zenoh_encoding") or S.zenoh_encoding(suffix)
            pub = session.declare_publisher(key, encoding=zenoh.Encoding(enc))
            self._decl.append(pub)
            self._outs[ch.id] = _Out(key, suffix, pub, suffix in S.ONE_SHOT)
        self._status_pub = session.declare_publisher(
            P.key(self.id, P.REPLAY_STATUS),
            encoding=zenoh.Encoding("application/json").with_schema(P.encoding_name("replay_status")),
        )
        self._decl.append(self._status_pub)
        self._decl.append(session.declare_queryable(P.key(self.id, P.INFO), answering(self._on_info)))
        self._decl.append(session.declare_queryable(P.key(self.id, P.CMD, "*"), answering(self._on_cmd)))
        control = answering(self._on_control)
        self._decl.append(session.declare_queryable(P.key(self.id, P.REPLAY_CONTROL), control))
        self._decl.append(session.liveliness().declare_token(alive))
        with self._lock:
            self._anchor_wall = time.monotonic()
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for obj in reversed(self._decl):
            with contextlib.suppress(zenoh.ZError):
                obj.undeclare()
        self._decl.clear()
        self._file.close()

    # ---------------------------------------------------------------------------------- control
    def _position_ns(self, now: float) -> int:
        """The playhead (log time, ns); call with the lock held."""
        if self._paused:
            return self._anchor_ns
        pos = self._anchor_ns + int((now - self._anchor_wall) * self.speed * 1e9)
        return min(pos, self.end_ns)

    def _reanchor(self, now: float) -> None:
        self._anchor_ns = self._position_ns(now)
        self._anchor_wall = now

    def status(self) -> P.ReplayStatus:
        with self._lock:
            pos = self._position_ns(time.monotonic())
            return P.ReplayStatus(
                t_s=max(0.0, (pos - self.start_ns) / 1e9),
                duration_s=self.duration_s,
                paused=self._paused,
                speed=self.speed,
                file=self.path.name,
                at_end=self._at_end,
                loop=self.loop,
            )

    def control(self, cmd: P.ReplayControl) -> P.ReplayStatus:
        """Apply a pause, play or seek (and a new speed); the status after it. :class:`RecordingError`
        for a seek beyond the end."""
        now = time.monotonic()
        with self._lock:
            if cmd.action == "seek":
                assert cmd.t_s is not None  # ReplayControl refuses a seek without it
                if cmd.t_s > self.duration_s + 1e-9:
                    end = f"{self.duration_s:.3f} s"
                    raise RecordingError(f"t_s {cmd.t_s:g} beyond the recording's end ({end})")
            if cmd.speed is not None:
                self._reanchor(now)
                self.speed = check_speed(cmd.speed)
            if cmd.action == "pause":
                self._reanchor(now)
                self._paused = True
            elif cmd.action == "play":
                if self._at_end:
                    self._seek_locked(self.start_ns, now)
                self._anchor_wall = now
                self._paused = False
            elif cmd.action == "seek":
                assert cmd.t_s is not None
                self._seek_locked(self.start_ns + int(cmd.t_s * 1e9), now)
        self._wake.set()
        return self.status()

    def _seek_locked(self, target_ns: int, now: float) -> None:
        self._anchor_ns = min(max(target_ns, self.start_ns), self.end_ns)
        self._anchor_wall = now
        self._at_end = False
        self._seek_gen += 1

    # ---------------------------------------------------------------------------------- queries
    def _on_info(self, query: zenoh.Query) -> None:
        enc = zenoh.Encoding("application/json").with_schema(P.encoding_name("robot_info"))
        query.reply(query.key_expr, self.info.to_json(), encoding=enc)

    def _state(self) -> P.OperatingState | None:
        for ch_id, out in self._outs.items():
            if out.suffix == P.OPERATING_STATE and ch_id in self._latest:
                with contextlib.suppress(P.ProtocolError):
                    return P.decode(P.OperatingState, self._latest[ch_id])
        return None

    def _on_cmd(self, query: zenoh.Query) -> None:
        reply = P.Reply(
            ok=False, error=f"this is a replay of {self.path.name}: it takes no commands", state=self._state()
        )
        query.reply_err(
            reply.to_json(), encoding=zenoh.Encoding("application/json").with_schema(P.encoding_name("reply"))
        )

    def _on_control(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else None
        try:
            status = self.control(P.decode(P.ReplayControl, payload))
        except (P.ProtocolError, RecordingError) as exc:
            err = P.Reply(ok=False, error=f"replay/control: {exc}")
            enc = zenoh.Encoding("application/json").with_schema(P.encoding_name("reply"))
            query.reply_err(err.to_json(), encoding=enc)
            return
        enc = zenoh.Encoding("application/json").with_schema(P.encoding_name("replay_status"))
        query.reply(query.key_expr, status.to_json(), encoding=enc)

    # -------------------------------------------------------------------------------- publishing
    def _payload(self, out: _Out, data: bytes) -> bytes:
        if out.suffix == P.OPERATING_STATE:
            with contextlib.suppress(ValueError):
                d = json.loads(data)
                if isinstance(d, dict):
                    d["io"] = "replay"
                    return json.dumps(d, separators=(",", ":")).encode()
        return data

    def _publish(self, channel_id: int, data: bytes, frame: bool = False) -> None:
        out = self._outs.get(channel_id)
        if out is None:
            return
        payload = self._payload(out, data)
        if not out.one_shot:
            self._latest[channel_id] = payload
        with contextlib.suppress(zenoh.ZError):
            out.publisher.put(payload)
        if not frame:
            self.published += 1

    def _publish_frame(self) -> None:
        for ch_id, payload in list(self._latest.items()):
            with contextlib.suppress(zenoh.ZError):
                self._outs[ch_id].publisher.put(payload)

    def _load_frame(self, at_ns: int) -> None:
        """The latest message of every (state) channel at or before ``at_ns``, published now."""
        self._latest.clear()
        want = {ch_id for ch_id, out in self._outs.items() if not out.one_shot}
        found: dict[int, bytes] = {}
        floor = at_ns - int(FRAME_LOOKBACK_S * 1e9)
        for _, ch, m in self._reader.iter_messages(
            topics=[self._summary.channels[c].topic for c in want] or None,
            ending_at=at_ns,
            log_time_order=True,
            reverse=True,
        ):
            if m.log_time < floor or len(found) == len(want):
                break
            if ch.id in want and ch.id not in found:
                found[ch.id] = m.data
        for ch_id, data in found.items():
            self._publish(ch_id, data, frame=True)

    def _messages_from(self, at_ns: int) -> Iterator[tuple[Schema | None, Channel, Message]]:
        topics = [self._summary.channels[c].topic for c in self._outs]
        return self._reader.iter_messages(topics=topics or None, starting_at=at_ns, log_time_order=True)

    def _publish_status(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self._status_pub.put(self.status().to_json())

    def _run(self) -> None:
        try:
            self._play()
        except Exception as exc:  # reported: the CLI ends with it
            self.error = exc
            if self.on_end is not None:
                with contextlib.suppress(Exception):
                    self.on_end()

    def _play(self) -> None:
        gen = -1
        it: Iterator[tuple[Schema | None, Channel, Message]] = iter(())
        pending: Message | None = None
        next_status = 0.0
        period = 1.0 / STATUS_HZ
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                seek = self._seek_gen != gen
                gen = self._seek_gen
                target = self._anchor_ns
            if seek:
                if gen:  # a seek (not the start): the frame at the target first, then on from there
                    self._load_frame(target)
                    target += 1
                it = self._messages_from(target)
                pending = None
            if now >= next_status:
                with self._lock:
                    held = self._paused
                if held:
                    self._publish_frame()
                self._publish_status()
                next_status = now + period
            with self._lock:
                paused = self._paused
            if paused:
                self._wake.wait(max(0.0, next_status - time.monotonic()))
                self._wake.clear()
                continue
            if pending is None:
                pending = next(it, (None, None, None))[2]
                if pending is None:
                    self._reached_end()
                    continue
            with self._lock:
                due = self._anchor_wall + (pending.log_time - self._anchor_ns) / (self.speed * 1e9)
            now = time.monotonic()
            if due <= now:
                self._publish(pending.channel_id, pending.data)
                pending = None
                continue
            self._wake.wait(min(due - now, max(0.0, next_status - now)))
            self._wake.clear()

    def _reached_end(self) -> None:
        now = time.monotonic()
        with self._lock:
            if self.loop:
                self._seek_locked(self.start_ns, now)
                return
            self._anchor_ns = self.end_ns
            self._anchor_wall = now
            self._paused = True
            self._at_end = True
        self._publish_status()
        if self.on_end is not None:
            with contextlib.suppress(Exception):
                self.on_end()
