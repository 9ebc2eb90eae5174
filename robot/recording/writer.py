"""The recorder: everything a robot publishes, into an MCAP file, losing nothing at the loop rate.

Samples wait in a Zenoh FIFO channel (filled by Zenoh's own thread, which never waits for Python's
GIL) for the writer thread, which reads each payload's ``seq`` and ``stamp``, writes it to its channel
and counts the gaps. The channel holds :data:`QUEUE_CAPACITY` samples: a writer that falls behind
costs memory, not messages. A sample's log time is its Zenoh timestamp, given as it arrives when the
session timestamps (``pneuma record`` turns that on: :func:`timestamping`), else the time the writer
took it (the summary says how far behind the writer fell).
"""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

import zenoh
from mcap.writer import CompressionType, Writer
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.errors import PneumaError
from pneuma.robot.recording import schema as S  # noqa: N812
from pneuma.robot.recording.seqcheck import SeqTrack

COMPRESSIONS = ("zstd", "lz4", "none")
INFO_METADATA = "pneuma.robot_info"
RECORDING_METADATA = "pneuma.recording"
SUMMARY_METADATA = "pneuma.recording_summary"
QUEUE_CAPACITY = 1 << 18
"""Samples the channel between Zenoh and the writer holds (at 10 kHz, 26 s of falling behind); full, it
holds Zenoh back, and the robot's transport drops what it cannot send."""
RAW_ENCODING = "application/octet-stream"
"""Message encoding of a payload that is not a JSON object (kept, on its own channel of the topic)."""


class RecordingError(PneumaError):
    """A recording could not be made, or a file is not a (readable) recording."""


def available_compression(name: str = "auto") -> str:
    """``auto``: zstd if its module is installed, else lz4, else none; a named one if installed."""
    have = {"none": True}
    for comp, module in (("zstd", "zstandard"), ("lz4", "lz4.frame")):
        try:
            __import__(module)
            have[comp] = True
        except ImportError:
            have[comp] = False
    if name == "auto":
        return next(c for c in COMPRESSIONS if have[c])
    if name not in have:
        raise RecordingError(f"compression {name!r}: use one of auto, {', '.join(COMPRESSIONS)}")
    if not have[name]:
        raise RecordingError(f"compression {name}: its Python module is not installed")
    return name


_COMPRESSION_TYPE = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


def timestamping(conf: zenoh.Config) -> zenoh.Config:
    """``conf`` with timestamping on: every sample gets its arrival time, taken by Zenoh's thread."""
    conf.insert_json5("timestamping/enabled", "true")
    return conf


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("pneuma")
    except Exception:  # an uninstalled checkout
        return "unknown"


@dataclass(frozen=True)
class TopicSummary:
    topic: str
    messages: int
    rate_hz: float
    first_seq: int | None
    last_seq: int | None
    missing: int
    """Sequence numbers never received."""
    gaps: str
    """The gaps in words (empty when there are none)."""
    restarts: int
    malformed: int
    """Payloads that were not a JSON object (recorded as raw bytes)."""


@dataclass(frozen=True)
class RecordingSummary:
    path: Path
    robot_id: str
    duration_s: float
    messages: int
    topics: dict[str, TopicSummary]
    file_bytes: int
    compression: str
    info: bool
    """Whether the robot's info was recorded."""
    max_lag_ms: float | None
    """Longest a message waited for the writer (None: the session gave no arrival timestamps)."""
    writer_cpu_s: float
    """CPU time of the writer thread."""
    process_cpu_s: float
    """CPU time of the whole process while recording (Zenoh's threads and the callbacks included)."""

    @property
    def missing(self) -> int:
        return sum(t.missing for t in self.topics.values())

    @property
    def rate_hz(self) -> float:
        return self.messages / self.duration_s if self.duration_s > 0 else 0.0

    def format(self) -> str:
        """The summary as printed by ``pneuma record``."""
        mb = self.file_bytes / 1e6
        lines = [
            f"recorded {self.path}: {self.duration_s:.1f} s, {self.messages} messages "
            f"({self.rate_hz:.0f}/s), {mb:.2f} MB ({self.compression}), robot info "
            f"{'recorded' if self.info else 'NOT recorded'}",
            f"{'topic':<44} {'messages':>9} {'rate Hz':>9} {'seq':>17} {'missing':>8}",
        ]
        for t in sorted(self.topics.values(), key=lambda t: t.topic):
            seq = "-" if t.first_seq is None else f"{t.first_seq}..{t.last_seq}"
            lines.append(f"{t.topic:<44} {t.messages:>9} {t.rate_hz:>9.1f} {seq:>17} {t.missing:>8}")
        gappy = [t for t in self.topics.values() if t.missing]
        if gappy:
            lines.append(f"GAPS: {self.missing} messages missing on {len(gappy)} topic(s)")
            lines += [f"  {t.topic}: {t.gaps}" for t in gappy]
        else:
            lines.append("no gaps: every topic's seq is contiguous")
        for t in self.topics.values():
            if t.restarts:
                lines.append(f"  {t.topic}: seq started again {t.restarts} time(s) (a new stream)")
            if t.malformed:
                lines.append(f"  {t.topic}: {t.malformed} payload(s) not JSON objects (kept as raw bytes)")
        lag = "n/a (no arrival timestamps)" if self.max_lag_ms is None else f"{self.max_lag_ms:.1f} ms"
        cpu = 100.0 * self.process_cpu_s / self.duration_s if self.duration_s > 0 else 0.0
        lines.append(
            f"recorder: writer lag peaked at {lag}; writer thread {self.writer_cpu_s:.2f} s CPU, "
            f"process {cpu:.0f} % of one core"
        )
        return "\n".join(lines)


@dataclass
class _Channel:
    id: int
    track: SeqTrack = field(default_factory=SeqTrack)
    raw_id: int | None = None
    malformed: int = 0
    counter: int = 0


class Recorder:
    """Records ``pneuma/<id>/**`` (the robot's messages, its command log, and the pivot stream other
    commanders send it) into an MCAP file.

    ``start(session, robot_id, path)`` subscribes, asks the robot for its info and returns;
    ``stop()`` writes the rest, closes the file and returns a :class:`RecordingSummary`. The session
    should timestamp samples (:func:`timestamping`) for exact receive times.

    Messages go into MCAP chunks of ``chunk_size`` bytes (before compression), each compressed and
    indexed whole: a recorder that is killed loses the chunk it was filling (256 KiB: about 0.1 s of
    a 1 kHz robot, 1 s at 150 Hz), and a replay's seek reads one chunk."""

    def __init__(self, compression: str = "auto", chunk_size: int = 1 << 18) -> None:
        self.compression = available_compression(compression)
        self.chunk_size = chunk_size
        self.info: P.RobotInfo | None = None
        self.path: Path | None = None
        self.robot_id = ""
        self._channels: dict[str, _Channel] = {}
        self._schemas: dict[type[P.Message], int] = {}
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._sub: Any = None
        self._file: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._error: BaseException | None = None
        self._max_lag_ns: int | None = None
        self._writer_cpu = 0.0
        self._t0 = 0.0
        self._cpu0 = 0.0
        self._started = False

    @property
    def running(self) -> bool:
        """Started and not stopped (a writer that failed is still running: ``stop()`` says why)."""
        return self._thread is not None and self._writer is not None

    @property
    def failed(self) -> BaseException | None:
        """What stopped the writer thread early (a full disk, say), if anything."""
        return self._error

    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic (while recording)."""
        return {k: c.track.count for k, c in list(self._channels.items())}

    # ------------------------------------------------------------------------------------ start
    def start(
        self,
        session: zenoh.Session,
        robot_id: str,
        path: str | Path,
        info_timeout_s: float = 3.0,
        require_info: bool = False,
    ) -> Recorder:
        """Begin recording robot ``robot_id`` into ``path`` (overwritten). Without an answer to the
        info query within ``info_timeout_s`` the recording goes on without it, unless
        ``require_info`` (then :class:`RecordingError`, and no file is left)."""
        if self._started:
            raise RecordingError("a Recorder records once: make a new one")
        self._started = True
        self.robot_id = P.check_robot_id(robot_id)
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise RecordingError(f"{self.path}: no such directory {self.path.parent}")
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115  (closed by stop())
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot write: {exc.strerror}") from None
        self._writer = Writer(
            self._file, chunk_size=self.chunk_size, compression=_COMPRESSION_TYPE[self.compression]
        )
        self._writer.start(profile="", library=f"pneuma {_version()} (pneuma.robot.recording)")
        self._writer.add_metadata(
            RECORDING_METADATA,
            {
                "robot_id": self.robot_id,
                "started_utc": datetime.now(UTC).isoformat(timespec="milliseconds"),
                "host": socket.gethostname(),
                "pneuma_version": _version(),
            },
        )
        self._t0 = time.monotonic()
        self._cpu0 = time.process_time()
        self._sub = session.declare_subscriber(
            P.key(self.robot_id, "**"), zenoh.handlers.FifoChannel(QUEUE_CAPACITY)
        )
        self._record_info(session, info_timeout_s)
        if self.info is None and require_info:
            self._abort()
            raise RecordingError(
                f"robot {self.robot_id} did not answer its info query within {info_timeout_s:g} s: is it "
                "running, and is this the endpoint it listens on?"
            )
        self._thread = threading.Thread(target=self._run, name="pneuma-recorder", daemon=True)
        self._thread.start()
        return self

    def _record_info(self, session: zenoh.Session, timeout_s: float) -> None:
        assert self._writer is not None
        key = P.key(self.robot_id, P.INFO)
        deadline = time.monotonic() + timeout_s
        while self.info is None and time.monotonic() < deadline:
            left = max(0.1, deadline - time.monotonic())
            for reply in session.get(key, timeout=min(left, 1.0)):
                if reply.ok is None or self.info is not None:
                    continue
                payload = reply.ok.payload.to_bytes()
                try:
                    self.info = P.decode(P.RobotInfo, payload)
                except P.ProtocolError:
                    continue
                # the queue is not being drained yet: the writer is this thread's alone
                self._write(key, payload, time.time_ns(), reply.ok.encoding)
                meta = {"json": payload.decode(), "robot_id": self.robot_id}
                self._writer.add_metadata(INFO_METADATA, meta)
            if self.info is None:
                time.sleep(0.1)

    # ----------------------------------------------------------------------------------- writing
    def _channel(self, topic: str, encoding: Any) -> _Channel:
        assert self._writer is not None
        model = S.model_for(topic)
        schema_id = 0
        if model is not None:
            schema_id = self._schemas.get(model, 0)
            if not schema_id:
                schema_id = self._writer.register_schema(
                    S.schema_name(model), S.SCHEMA_ENCODING, S.schema_data(model)
                )
                self._schemas[model] = schema_id
        meta = {"zenoh_encoding": str(encoding)} if encoding is not None else {}
        ch = _Channel(self._writer.register_channel(topic, S.MESSAGE_ENCODING, schema_id, meta))
        self._channels[topic] = ch
        return ch

    def _write(self, topic: str, payload: bytes, t_ns: int, encoding: Any) -> None:
        assert self._writer is not None
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._channel(topic, encoding)
        try:
            obj = json.loads(payload)
            if not isinstance(obj, dict):
                raise ValueError("not an object")
        except ValueError:  # garbage on a key (say the pivot stream): kept, raw, on its own channel
            ch.malformed += 1
            ch.track.count += 1
            if ch.raw_id is None:
                ch.raw_id = self._writer.register_channel(topic, RAW_ENCODING, 0, {"malformed": "true"})
            ch.counter += 1
            self._writer.add_message(ch.raw_id, t_ns, payload, t_ns, ch.counter & 0xFFFFFFFF)
            return
        seq = obj.get("seq")
        stamp = obj.get("stamp")
        publish = t_ns
        if isinstance(stamp, float | int) and 0.0 <= stamp < 1e10:
            publish = int(stamp * 1e9)
        ch.track.add(seq)
        if isinstance(seq, int) and 0 <= seq < 1 << 32:
            sequence = seq
        else:
            ch.counter += 1
            sequence = ch.counter & 0xFFFFFFFF
        self._writer.add_message(ch.id, t_ns, payload, publish, sequence)

    def _run(self) -> None:
        cpu0 = time.thread_time()
        try_recv = self._sub.try_recv
        write = self._write
        lag = 0
        try:
            while True:
                sample = try_recv()
                if sample is None:
                    if self._stopping.is_set():
                        break
                    time.sleep(0.001)
                    continue
                ts = sample.timestamp
                now = time.time_ns()
                t_ns = now if ts is None else ts.get_time_as_ntp64().as_nanos()
                write(str(sample.key_expr), sample.payload.to_bytes(), t_ns, sample.encoding)
                if ts is not None and now - t_ns > lag:
                    lag = now - t_ns
                    self._max_lag_ns = lag
        except BaseException as exc:  # a full disk, say: reported by stop()
            self._error = exc
        finally:
            self._writer_cpu = time.thread_time() - cpu0

    # -------------------------------------------------------------------------------------- stop
    def stop(self) -> RecordingSummary:
        """Stop listening, write what is queued, finish the file; the summary of the recording."""
        if self._writer is None or self._file is None or self.path is None:
            raise RecordingError("this recorder is not recording")
        duration = time.monotonic() - self._t0
        cpu = time.process_time() - self._cpu0
        self._stopping.set()  # the writer empties the channel, then ends
        if self._thread is not None:
            self._thread.join()
        if self._sub is not None:
            with contextlib.suppress(zenoh.ZError):
                self._sub.undeclare()
            self._sub = None
        if self._error is not None:
            self._writer = None
            with contextlib.suppress(Exception):
                self._file.close()
            raise RecordingError(f"{self.path}: the recording failed: {self._error}") from self._error
        topics = {
            topic: TopicSummary(
                topic=topic,
                messages=ch.track.count,
                rate_hz=ch.track.count / duration if duration > 0 else 0.0,
                first_seq=ch.track.first,
                last_seq=ch.track.last,
                missing=ch.track.missing,
                gaps=ch.track.describe_gaps(),
                restarts=ch.track.restarts,
                malformed=ch.malformed,
            )
            for topic, ch in self._channels.items()
        }
        messages = sum(t.messages for t in topics.values())
        self._writer.add_metadata(
            SUMMARY_METADATA,
            {
                "duration_s": f"{duration:.3f}",
                "messages": str(messages),
                "missing": str(sum(t.missing for t in topics.values())),
                "max_lag_ms": "n/a" if self._max_lag_ns is None else f"{self._max_lag_ns / 1e6:.1f}",
            },
        )
        self._writer.finish()
        self._file.close()
        self._writer = None
        return RecordingSummary(
            path=self.path,
            robot_id=self.robot_id,
            duration_s=duration,
            messages=messages,
            topics=topics,
            file_bytes=self.path.stat().st_size,
            compression=self.compression,
            info=self.info is not None,
            max_lag_ms=None if self._max_lag_ns is None else self._max_lag_ns / 1e6,
            writer_cpu_s=self._writer_cpu,
            process_cpu_s=cpu,
        )

    def _abort(self) -> None:
        if self._sub is not None:
            with contextlib.suppress(zenoh.ZError):
                self._sub.undeclare()
            self._sub = None
        if self._file is not None:
            self._file.close()
        if self.path is not None:
            self.path.unlink(missing_ok=True)
        self._writer = None
