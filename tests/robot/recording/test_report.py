"""The report: one self-contained HTML file naming every metric; metrics computed as the experiments
define them, beside the paper's figures; ``pneuma experiment --report``."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.recording import schema as S  # noqa: N812
from pneuma.robot.recording.reader import read_recording
from pneuma.robot.recording.report import METRICS, PAPER, build_report, force_metrics, recording_metrics

EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.IGNORECASE)


def _self_contained(page: str) -> None:
    assert not EXTERNAL.search(page), EXTERNAL.search(page)
    assert "<link" not in page and "<script" not in page and "@import" not in page


def test_report_of_a_robot_recording(pneuma_run, robot_recording, tmp_path: Path) -> None:
    """``pneuma report FILE --out R.html``: the robot's info, every metric by name with the paper's
    figures beside the force and pivot metrics, the topics with their rates, the commands with who
    sent them, the plots inline; no external asset."""
    out = tmp_path / "r.html"
    r = pneuma_run("report", str(robot_recording.path), "--out", str(out), timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"wrote {out}"
    page = out.read_text()
    _self_contained(page)
    for name in METRICS:
        assert f"<code>{name}</code>" in page, name
    assert "wrist-forceps" in page and "arm1" in page and "io</td><td>sim" in page
    assert "0.48" in page and "seed 000 4.2, Fig. 9" in page  # force-z's max error, beside ours
    assert "seed 002 4.3" in page  # pivot's psi error
    for topic in read_recording(robot_recording.path).topics:
        assert f"<code>{topic}</code>" in page
    assert "test:alice" in page and "test:bob" in page and "stability limit" in page
    assert page.count('src="data:image/png;base64,') >= 3  # joints, forces, pressures


def test_default_out_is_beside_the_recording(pneuma_run, robot_recording, tmp_path: Path) -> None:
    copy = tmp_path / "copy.mcap"
    copy.write_bytes(robot_recording.path.read_bytes())
    r = pneuma_run("report", str(copy), timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "copy.html").is_file()


# -------------------------------------------------------------------------- metrics, synthetic
def _write(path: Path, messages: list[tuple[str, float, P.Published]]) -> None:
    """A recording as the recorder writes it (schema per model, JSON), log time = stamp."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start("", "test")
        schemas: dict[type, int] = {}
        channels: dict[str, int] = {}
        for suffix, t, msg in messages:
            model = type(msg)
            if model not in schemas:
                schemas[model] = w.register_schema(S.schema_name(model), "jsonschema", S.schema_data(model))
            topic = P.key("arm1", suffix)
            if topic not in channels:
                channels[topic] = w.register_channel(topic, "json", schemas[model])
            ns = int(1e9 * (1000.0 + t))
            w.add_message(channels[topic], ns, msg.to_json().encode(), int(t * 1e9), msg.seq)
        w.finish()


def test_metrics_of_a_synthetic_pivot_and_force_recording(tmp_path: Path) -> None:
    """Pivot yaw measured 0.01 rad off its setpoint, depth 2 mm off, rcm error up to 1.5 mm; a z
    force estimate 0.3 N high on a 0..3 N true force: the report's metrics are those numbers (the
    error ratio as the experiments define it, max error / max force), beside the paper's."""
    msgs: list[tuple[str, float, P.Published]] = []
    n = 200
    for i in range(n):
        t = 0.01 * i
        true_z = 3.0 * math.sin(math.pi * i / (n - 1))
        msgs += [
            (P.PIVOT_SETPOINT_JS, t, P.PivotState(seq=i, stamp=t, position=[0.1, 0.0, 0.1, 0.0])),
            (
                P.PIVOT_MEASURED_JS,
                t,
                P.PivotState(seq=i, stamp=t, position=[0.11, 0.0, 0.102, 0.0], rcm_error_m=1.5e-3 * i / n),
            ),
            (
                P.FORCEPS_MEASURED_CF,
                t,
                P.ForcepsWrench(
                    seq=i, stamp=t, force=[0.0, 0.0, true_z + 0.3], force_valid=[True] * 3, grasp_force=0.0
                ),
            ),
            (
                P.SIM_TRUTH,
                t,
                P.SimTruth(
                    seq=i,
                    stamp=t,
                    arm_position=[0.0] * 6,
                    forceps_position=[0.0] * 3,
                    jig_force=[0.0, 0.0, true_z],
                    grasp_force=0.0,
                    grasper_torque_nm=0.0,
                    wall_force=[0.0] * 3,
                ),
            ),
        ]
    path = tmp_path / "synthetic.mcap"
    _write(path, msgs)
    rec = read_recording(path)
    m = {x.name: x for x in recording_metrics(rec)}
    assert list(m) == list(METRICS)
    assert m["pivot_max_err_yaw_deg"].value == pytest.approx(math.degrees(0.01))
    assert m["pivot_max_err_depth_mm"].value == pytest.approx(2.0)
    assert m["pivot_max_err_pitch_deg"].value == 0.0
    assert m["rcm_error_max_mm"].value == pytest.approx(1.5 * (n - 1) / n)
    assert m["force_z_max_error_n"].value == pytest.approx(0.3)
    assert m["force_z_mean_error_n"].value == pytest.approx(0.3)
    assert m["force_z_error_ratio"].value == pytest.approx(0.1, rel=1e-3)
    assert m["force_y_error_ratio"].value is None and "no contact" in m["force_y_error_ratio"].note
    assert m["arm_max_tracking_err_deg"].value is None
    from pneuma.robot.experiments.registry import EXPERIMENTS

    for name, (exp, key) in PAPER.items():
        assert m[name].paper == EXPERIMENTS[exp].paper.get(key), name
    assert m["force_z_max_error_n"].paper == 0.48 and "Fig. 9" in m["force_z_max_error_n"].paper_ref
    assert m["pivot_max_err_yaw_deg"].paper == 2.0
    page = build_report(rec)
    _self_contained(page)
    assert page.count('src="data:image/png;base64,') == 3  # pivot, rcm error, forces


def test_force_metrics_are_the_experiments_definitions() -> None:
    """The same numbers as robot.experiments.forceps computes (max and mean |error|, max |true|,
    max error / max force)."""
    est = np.array([0.0, 1.2, 2.1, 0.9, -0.1])
    true = np.array([0.0, 1.0, 2.5, 1.0, 0.0])
    fm = force_metrics(est, true)
    err = np.abs(est - true)
    assert fm == {
        "max_error_n": float(err.max()),
        "mean_error_n": float(err.mean()),
        "max_force_n": 2.5,
        "error_ratio": float(err.max() / 2.5),
    }
    assert math.isinf(force_metrics(np.array([0.1]), np.array([0.0]))["error_ratio"])


# ------------------------------------------------------------------------------- experiments
@pytest.mark.slow
def test_experiment_report(pneuma_run, tmp_path: Path) -> None:
    """``pneuma experiment force-z --report DIR``: DIR/force-z.html with the metrics beside the
    paper's, the parameters, the plot inline; self-contained; the JSON still as before."""
    r = pneuma_run(
        "experiment",
        "force-z",
        "--set",
        "periods=0.5",
        "--set",
        "identify=0",
        "--report",
        str(tmp_path),
        "--json",
        str(tmp_path / "fz.json"),
        timeout=180,
    )
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "force-z.html").read_text()
    _self_contained(page)
    doc = json.loads((tmp_path / "fz.json").read_text())
    for k in doc["metrics"]:
        assert f"<code>{k}</code>" in page
    assert "0.48" in page and "seed 000 4.2, Fig. 9" in page
    assert page.count('src="data:image/png;base64,') == 1
    r = pneuma_run("experiment", "force-z", "--report", str(tmp_path / "nowhere"))
    assert r.returncode == 1 and "--report" in r.stderr and "no such directory" in r.stderr
