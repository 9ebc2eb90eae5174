"""The recorder: a 1 kHz robot recorded without gaps and read back with the mcap library; commands
recorded with who sent them; gaps, garbage and a missing robot reported; damaged files still read."""

from __future__ import annotations

import contextlib
import json
import subprocess
import time
from collections import defaultdict
from pathlib import Path

import pytest
import zenoh
from _rec_helpers import ROBOT, deep_tx_config, free_endpoint, open_session, pneuma_cmd, robot_process
from mcap.reader import make_reader
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.node.config import robot_config
from pneuma.robot.recording import schema as S  # noqa: N812
from pneuma.robot.recording.reader import read_recording
from pneuma.robot.recording.seqcheck import SeqTrack
from pneuma.robot.recording.writer import INFO_METADATA, RAW_ENCODING, Recorder, RecordingError


# ---------------------------------------------------------------------------------- 1 kHz robot
@pytest.mark.slow
def test_a_1khz_robot_is_recorded_losing_nothing_a_witness_got_and_reads_back_with_mcap(
    tmp_path: Path,
) -> None:
    """``pneuma robot --publish-hz 1000`` recorded by ``pneuma record`` for 4 s: the recorder loses
    nothing a witness subscriber received (a robot starved of CPU may still drop one or two on its
    way out, which the summary then reports as gaps); read back with mcap's own reader, every
    channel has its pneuma JSON Schema, every message decodes with P.decode as its model, publish
    time is the stamp, and the robot's info is there as a message and as metadata."""
    endpoint = free_endpoint()
    conf = deep_tx_config(tmp_path / "robot.json5", endpoint)
    out = tmp_path / "fast.mcap"
    witness: dict[str, list[int]] = defaultdict(list)

    def witnessed(sample: zenoh.Sample) -> None:
        with contextlib.suppress(ValueError, KeyError, TypeError):
            witness[str(sample.key_expr)].append(int(json.loads(sample.payload.to_bytes())["seq"]))

    with (
        robot_process("--publish-hz", "1000", "--zenoh-config", str(conf), endpoint=endpoint),
        open_session(endpoint) as s,
    ):
        sub = s.declare_subscriber(P.key(ROBOT, "**"), witnessed)
        r = subprocess.run(
            pneuma_cmd("record", "--out", str(out), "--connect", endpoint, "--duration", "4"),
            capture_output=True,
            text=True,
            timeout=60,
        )
        sub.undeclare()
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr
    # a robot starved of CPU can still lose a message on its way out, before any subscriber sees
    # it: a witness subscriber misses it too. The summary then names the gap; the recorder may
    # lose nothing more (below).
    assert "no gaps" in r.stdout or "GAPS" in r.stdout, r.stdout

    by_topic: dict[str, list[int]] = defaultdict(list)
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for ch in summary.channels.values():
            assert ch.message_encoding == "json"
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema"
            assert schema.name.startswith("pneuma.") and schema.name.endswith(f"/{P.SCHEMA_VERSION}")
            model = S.model_for(ch.topic)
            assert model is not None, ch.topic
            assert json.loads(schema.data) == model.model_json_schema()
        for _, ch, msg in reader.iter_messages():
            model = S.model_for(ch.topic)
            assert model is not None
            decoded = P.decode(model, msg.data)
            if isinstance(decoded, P.Published):
                assert msg.publish_time == int(decoded.stamp * 1e9)
                assert msg.sequence == decoded.seq
                by_topic[ch.topic].append(decoded.seq)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert P.decode(P.RobotInfo, meta[INFO_METADATA]["json"]).publish_hz == 1000.0
    for topic, seqs in by_topic.items():
        missing = set(range(seqs[0], seqs[-1] + 1)) - set(seqs)
        lost = missing & set(witness[topic])
        assert not lost, f"{topic}: the recorder lost what a witness got: {sorted(lost)}"
        assert len(missing) <= 0.001 * len(seqs), f"{topic}: {len(missing)} missing"
    arm = by_topic[P.key(ROBOT, P.ARM_MEASURED_JS)]
    assert len(arm) >= 4 * 250, f"{len(arm) / 4:.0f} Hz"  # ~800 Hz on an idle 2-CPU host
    rec = read_recording(out)
    assert rec.complete
    assert rec.missing() <= 0.001 * rec.messages
    assert rec.info is not None and rec.info.robot_id == ROBOT
    assert rec.get(P.INFO), "the info is also a message on pneuma/arm1/info"


# ------------------------------------------------------------------------------------- commands
def test_commands_are_recorded_with_who_sent_them(robot_recording) -> None:
    """The in-process recording of the session fixture: command_log holds test:alice's enable (ok)
    and test:bob's haptic_gain 1000 (refused, with the reason); the summary agrees with the file."""
    rec = read_recording(robot_recording.path)
    log = [d for _, d in rec.get(P.COMMAND_LOG)]
    assert [(d["who"], d["verb"], d["ok"]) for d in log] == [
        ("test:alice", "enable", True),
        ("test:bob", "haptic_gain", False),
    ]
    assert "stability limit" in log[1]["reason"]
    assert json.loads(log[1]["payload"]) == {"beta": 1000.0}
    summary = robot_recording.summary
    assert summary.info and summary.missing == 0 == rec.missing()
    assert summary.messages == rec.messages
    assert {t: s.messages for t, s in summary.topics.items()} == {t: len(m) for t, m in rec.topics.items()}
    assert "no gaps" in summary.format()


def test_the_pivot_stream_other_commanders_send_is_recorded_and_garbage_kept_raw(tmp_path: Path) -> None:
    """Two setpoints and a garbage payload on pivot/servo_jp while recording: the setpoints are on
    the topic (ServoPivot schema), the garbage is counted and kept on a raw channel of the topic.
    (The session does not timestamp: log times are when the writer took each sample.)"""
    path = tmp_path / "servo.mcap"
    with robot_process() as robot, open_session(robot.endpoint) as s:
        rec = Recorder().start(s, ROBOT, path, require_info=True)
        pub = s.declare_publisher(P.key(ROBOT, P.PIVOT_SERVO_JP))
        good = b'{"seq": %d, "position": [0.0, 0.0, 0.1, 0.0]}'
        for payload in (good % 0, b"garbage\xff", good % 1):
            pub.put(payload)
            time.sleep(0.05)
        pub.undeclare()
        time.sleep(0.3)
        summary = rec.stop()
    topic = P.key(ROBOT, P.PIVOT_SERVO_JP)
    assert summary.topics[topic].malformed == 1
    assert summary.max_lag_ms is None and "no arrival timestamps" in summary.format()
    back = read_recording(path)
    assert [d["seq"] for _, d in back.topics[topic]] == [0, 1]
    assert back.schemas[topic] == P.encoding_name("servo_pivot")
    assert back.malformed == {topic: 1}
    with open(path, "rb") as f:
        raws = [m.data for _, ch, m in make_reader(f).iter_messages() if ch.message_encoding == RAW_ENCODING]
    assert raws == [b"garbage\xff"]


# -------------------------------------------------------------------------------- in process
@pytest.fixture
def fake_robot() -> tuple[zenoh.Session, str]:
    """A session that listens (the 'robot') and answers info with the nominal robot's."""
    endpoint = free_endpoint()
    s = zenoh.open(robot_config(listen=endpoint))
    yield s, endpoint
    s.close()


def _info() -> str:
    from pneuma.robot.model.params import NOMINAL

    lim = NOMINAL.pivot
    return P.RobotInfo(
        robot_id="fake",
        io="sim",
        instrument=P.Instrument.WRIST_FORCEPS,
        rate_hz=1000.0,
        publish_hz=100.0,
        arm_joint_names=["q0"],
        forceps_joint_names=["q1"],
        pivot_limits=P.PivotLimits(
            yaw_rad=list(lim.yaw_range_rad),
            pitch_rad=list(lim.pitch_range_rad),
            depth_m=list(lim.depth_range_m),
            roll_rad=list(lim.roll_range_rad),
            cone_half_angle_rad=lim.cone_half_angle_rad,
        ),
        haptic_gain_max=1.0,
        default_rcm_m=[0.0, 0.0, 0.0],
        servo_timeout_s=0.05,
        urdf="<robot/>",
    ).to_json()


def test_gaps_are_found_and_reported(fake_robot, tmp_path: Path) -> None:
    """Events with seq 0-4 then 8-9 (5, 6, 7 never sent): the summary and the reader both count 3
    missing in one gap, and the summary's text says GAPS."""
    robot, endpoint = fake_robot
    q = robot.declare_queryable(P.key("fake", P.INFO), lambda query: query.reply(query.key_expr, _info()))
    with open_session(endpoint, stamped=True) as s:
        rec = Recorder(compression="lz4").start(s, "fake", tmp_path / "gaps.mcap", require_info=True)
        time.sleep(0.3)
        for seq in (0, 1, 2, 3, 4, 8, 9):
            ev = P.Event(seq=seq, stamp=0.01 * seq, kind="test", detail=str(seq))
            robot.put(P.key("fake", P.EVENTS), ev.to_json())
        time.sleep(0.5)
        summary = rec.stop()
    q.undeclare()
    topic = P.key("fake", P.EVENTS)
    assert summary.topics[topic].missing == 3
    assert "after 4 came 8" in summary.topics[topic].gaps
    assert "GAPS: 3 messages missing" in summary.format()
    assert summary.compression == "lz4"
    back = read_recording(tmp_path / "gaps.mcap")
    assert back.gaps() == {topic: [(4, 8)]}
    assert back.info is not None and back.info.robot_id == "fake"


def test_no_robot_means_a_clear_error_and_no_file(tmp_path: Path) -> None:
    endpoint = free_endpoint()
    robot = zenoh.open(robot_config(listen=endpoint))
    try:
        with open_session(endpoint) as s, pytest.raises(RecordingError, match="did not answer its info"):
            Recorder().start(s, "ghost", tmp_path / "x.mcap", info_timeout_s=0.5, require_info=True)
    finally:
        robot.close()
    assert not (tmp_path / "x.mcap").exists()


def test_seq_track_counts_gaps_and_restarts() -> None:
    t = SeqTrack()
    for s in (5, 6, 9, 10, 0, 1, 1, 4, None):
        t.add(s)
    assert (t.count, t.first, t.last, t.missing, t.n_gaps, t.restarts) == (9, 5, 4, 4, 2, 2)
    assert t.gaps == [(6, 9), (1, 4)]
    assert t.describe_gaps() == "4 missing in 2 gaps (after 6 came 9; after 1 came 4)"


def test_a_damaged_recording_is_still_read(robot_recording, tmp_path: Path) -> None:
    """The fixture's file cut in half (no summary): read_recording reads what its whole chunks
    hold, says it is not complete; the replay refuses it with the reason."""
    data = robot_recording.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    rec = read_recording(cut)
    assert not rec.complete
    assert 0 < rec.messages < read_recording(robot_recording.path).messages
    from pneuma.robot.recording.replay import Replay

    with pytest.raises(RecordingError, match="no MCAP summary"):
        Replay(cut)


# ---------------------------------------------------------------------------------------- CLI
def test_record_cli_errors_are_one_clear_line(pneuma_run, tmp_path: Path) -> None:
    cases = [
        (["record", "--out", str(tmp_path / "x.mcap"), "--duration", "0"], "--duration 0"),
        (["record", "--out", str(tmp_path / "no" / "x.mcap")], "no such directory"),
        (["record", "--out", str(tmp_path / "x.mcap"), "--id", "a/b"], "robot id"),
        (
            ["record", "--out", str(tmp_path / "x.mcap"), "--connect", free_endpoint(), "--duration", "1"],
            "did not answer its info query",
        ),
    ]
    exists = tmp_path / "exists.mcap"
    exists.write_bytes(b"")
    cases.append((["record", "--out", str(exists)], "exists"))
    for args, words in cases:
        r = pneuma_run(*args)
        assert r.returncode == 1, (args, r.stderr)
        assert r.stderr.startswith("pneuma record: ") and words in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "x.mcap").exists()


def test_a_writer_that_fails_says_why_at_stop(fake_robot, tmp_path: Path, monkeypatch) -> None:
    """The disk fills (the write raises): the recorder stays 'running' until stop(), which raises
    a RecordingError with the cause."""
    robot, endpoint = fake_robot
    with open_session(endpoint, stamped=True) as s:
        rec = Recorder().start(s, "fake", tmp_path / "full.mcap", info_timeout_s=0.2)

        def full(*_: object) -> None:
            raise OSError(28, "No space left on device")

        assert rec._writer is not None
        monkeypatch.setattr(rec._writer, "add_message", full)
        deadline = time.monotonic() + 5.0
        seq = 0
        while rec.failed is None:  # (until the robot's session has heard of the subscription)
            assert time.monotonic() < deadline, "the write never happened"
            robot.put(P.key("fake", P.EVENTS), P.Event(seq=seq, stamp=0.0, kind="k", detail="d").to_json())
            seq += 1
            time.sleep(0.05)
        assert rec.running
        with pytest.raises(RecordingError, match="No space left on device"):
            rec.stop()
        assert not rec.running
