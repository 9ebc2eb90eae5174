"""Reading a recording back (with the ``mcap`` library's own reader): per topic, decoded, with its gaps.

A file whose recorder did not stop cleanly (killed, power lost) has no summary; what its complete
chunks hold is still read, and :attr:`Recording.complete` is False.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.exceptions import McapError
from mcap.reader import McapReader, NonSeekingReader, make_reader
from mcap.records import Channel, Message, Schema
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.recording import schema as S  # noqa: N812
from pneuma.robot.recording.seqcheck import SeqTrack
from pneuma.robot.recording.writer import INFO_METADATA, RAW_ENCODING, RECORDING_METADATA, RecordingError

MAGIC = b"\x89MCAP0\r\n"


def check_file(path: str | Path) -> Path:
    """``path`` if it exists and begins as an MCAP file does; else :class:`RecordingError` saying which."""
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: no such file")
    if not p.is_file():
        raise RecordingError(f"{p}: not a file")
    try:
        with open(p, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise RecordingError(f"{p}: cannot read: {exc.strerror}") from None
    if head != MAGIC:
        raise RecordingError(f"{p}: not an MCAP file (it does not begin with the MCAP magic bytes)")
    return p


def open_reader(path: str | Path) -> tuple[IO[bytes], McapReader]:
    """The file (caller closes it) and a seeking reader over it, after :func:`check_file`."""
    p = check_file(path)
    f = open(p, "rb")  # noqa: SIM115  (returned to the caller)
    return f, make_reader(f)


@dataclass
class Recording:
    path: Path
    topics: dict[str, list[tuple[int, dict[str, Any]]]]
    """Per topic, in log-time order: (log time ns, the decoded JSON payload)."""
    info: P.RobotInfo | None
    metadata: dict[str, dict[str, str]]
    schemas: dict[str, str]
    """Per topic, its schema's name (``pneuma.joint_state/1``); absent for a schemaless channel."""
    encodings: dict[str, str]
    """Per topic, the message encoding of its (JSON) channel."""
    malformed: dict[str, int] = field(default_factory=dict)
    """Per topic, payloads recorded raw because they were not JSON objects."""
    complete: bool = True
    """False for a file without its summary (the recorder did not stop cleanly)."""
    start_ns: int = 0
    end_ns: int = 0

    @property
    def robot_id(self) -> str:
        if self.info is not None:
            return self.info.robot_id
        rid = self.metadata.get(RECORDING_METADATA, {}).get("robot_id")
        if rid:
            return rid
        for topic in self.topics:
            split = S.split_topic(topic)
            if split is not None:
                return split[0]
        return "unknown"

    @property
    def duration_s(self) -> float:
        return max(0.0, (self.end_ns - self.start_ns) / 1e9)

    @property
    def messages(self) -> int:
        return sum(len(v) for v in self.topics.values())

    def topic(self, suffix: str) -> str:
        """The full topic of a key suffix for this recording's robot: ``pneuma/<id>/<suffix>``."""
        return f"{P.PREFIX}/{self.robot_id}/{suffix}"

    def get(self, suffix: str) -> list[tuple[int, dict[str, Any]]]:
        """The messages of ``pneuma/<id>/<suffix>`` (empty if none)."""
        return self.topics.get(self.topic(suffix), [])

    def seq_tracks(self) -> dict[str, SeqTrack]:
        """Per topic, its ``seq`` numbers checked (in log-time order, i.e. as received)."""
        out: dict[str, SeqTrack] = {}
        for topic, msgs in self.topics.items():
            track = SeqTrack()
            for _, d in msgs:
                track.add(d.get("seq"))
            out[topic] = track
        return out

    def gaps(self) -> dict[str, list[tuple[int, int]]]:
        """Per topic with missing ``seq`` numbers, its gaps as (last seen, next seen); ``{}``: none."""
        return {t: tr.gaps for t, tr in self.seq_tracks().items() if tr.missing}

    def missing(self) -> int:
        return sum(tr.missing for tr in self.seq_tracks().values())


def read_recording(path: str | Path, topics: Iterable[str] | None = None) -> Recording:
    """Every message of the file (or of ``topics``), decoded, with the robot's info and the file's
    metadata. :class:`RecordingError` if the file is missing or not MCAP."""
    p = check_file(path)
    wanted = None if topics is None else list(topics)
    with open(p, "rb") as f:
        reader = make_reader(f)
        try:
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError):
            summary = None  # no footer, or a footer pointing nowhere: read what is there
        rec = Recording(p, {}, None, {}, {}, {})
        rec.complete = summary is not None
        try:
            if rec.complete:
                _collect(rec, reader.iter_messages(topics=wanted, log_time_order=True))
                for md in reader.iter_metadata():
                    rec.metadata[md.name] = dict(md.metadata)
            else:
                _read_damaged(rec, f, wanted)
        except (McapError, struct.error) as exc:
            raise RecordingError(f"{p}: damaged MCAP file ({exc or type(exc).__name__})") from None
    for topic, msgs in rec.topics.items():
        msgs.sort(key=lambda m: m[0])  # a damaged file is read in file order
        if msgs:
            rec.start_ns = min(rec.start_ns or msgs[0][0], msgs[0][0])
            rec.end_ns = max(rec.end_ns, msgs[-1][0])
        split = S.split_topic(topic)
        if split is not None and split[1] == P.INFO and rec.info is None:
            rec.info = _info(json.dumps(msgs[-1][1]))
    if rec.info is None and INFO_METADATA in rec.metadata:
        rec.info = _info(rec.metadata[INFO_METADATA].get("json", ""))
    return rec


def _info(text: str) -> P.RobotInfo | None:
    try:
        return P.decode(P.RobotInfo, text)
    except P.ProtocolError:
        return None


def _collect(rec: Recording, records: Iterable[tuple[Schema | None, Channel, Message]]) -> None:
    for schema, channel, message in records:
        topic = channel.topic
        if channel.message_encoding == RAW_ENCODING:
            rec.malformed[topic] = rec.malformed.get(topic, 0) + 1
            continue
        if topic not in rec.encodings:
            rec.encodings[topic] = channel.message_encoding
            if schema is not None:
                rec.schemas[topic] = schema.name
        try:
            data = json.loads(message.data)
        except ValueError:
            rec.malformed[topic] = rec.malformed.get(topic, 0) + 1
            continue
        rec.topics.setdefault(topic, []).append((message.log_time, data))


def _read_damaged(rec: Recording, f: IO[bytes], wanted: list[str] | None) -> None:
    """What a file without a summary still holds: every complete chunk, up to the damage."""
    f.seek(0)
    got: list[tuple[Schema | None, Channel, Message]] = []
    try:
        for item in NonSeekingReader(f).iter_messages(topics=wanted, log_time_order=False):
            got.append(item)
    except (McapError, struct.error, EOFError):
        pass  # the end of what was written
    _collect(rec, got)
