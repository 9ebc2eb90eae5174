"""``pneuma experiment``: the listing, the JSON contract, the plot, and refusals."""

from __future__ import annotations

import json

import pytest


def test_list_names_every_experiment_with_its_parameters(pneuma) -> None:
    r = pneuma("experiment", "--list")
    assert r.returncode == 0, r.stderr
    for name in ("forceps-tracking", "forceps-steps", "force-z", "force-y", "force-grasp"):
        assert name in r.stdout
    assert "amplitude_deg in [" in r.stdout


def test_json_has_the_documented_keys_and_the_papers_figures(pneuma, tmp_path) -> None:
    out = tmp_path / "fz.json"
    png = tmp_path / "fz.png"
    r = pneuma(
        "experiment", "force-z", "--set", "periods=0.5", "--json", str(out), "--plot", str(png), timeout=120
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert set(doc) == {"experiment", "params", "metrics", "paper"}
    assert doc["experiment"] == "force-z"
    assert doc["params"]["periods"] == 0.5
    assert {"max_error_n", "mean_error_n", "max_force_n", "error_ratio"} <= set(doc["metrics"])
    assert doc["paper"]["max_error_n"] == 0.48
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "paper" in r.stdout and "Pneuma" in r.stdout
    assert "100%" in r.stderr, "a progress bar runs on stderr"


def test_unknown_key_is_refused_with_the_valid_keys(pneuma) -> None:
    r = pneuma("experiment", "force-z", "--set", "bogus=1")
    assert r.returncode == 1
    assert "unknown parameter 'bogus'" in r.stderr and "freq_hz in [" in r.stderr
    assert "Traceback" not in r.stderr


def test_malformed_set_and_unknown_experiment_are_refused(pneuma) -> None:
    r = pneuma("experiment", "force-z", "--set", "periods")
    assert r.returncode == 1 and "KEY=VALUE" in r.stderr
    r = pneuma("experiment", "no-such-thing")
    assert r.returncode == 1 and "force-z" in r.stderr
    assert "Traceback" not in r.stderr


def test_draws_runs_each_mismatch_draw_and_tabulates_them(pneuma, tmp_path) -> None:
    """--draws 0,1: one run per draw (each its own plant: the registered RCM's offset, which the
    mismatch moves, differs), a row per metric with the median and range, and every draw in the JSON."""
    out = tmp_path / "pivot.json"
    r = pneuma(
        "experiment", "pivot", "--draws", "0,1", "--set", "periods=0.5", "--json", str(out), timeout=180
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert set(doc["draws"]) == {"0", "1"} and "mismatch_seed" not in doc["params"]
    offsets = [doc["draws"][d]["rcm_registered_offset_mm"] for d in ("0", "1")]
    assert offsets[0] != offsets[1]
    row = next(line for line in r.stdout.splitlines() if line.startswith("rcm_error_rms_mm"))
    assert len(row.split()) == 1 + 2 + 1 + 3 + 1, row  # name, two draws, median, "lo .. hi", paper


def test_draws_are_refused_with_the_forms_they_take() -> None:
    from pneuma.robot.cli.experiment_cmd import parse_draws
    from pneuma.robot.errors import ParameterError

    assert parse_draws("0-4") == [0, 1, 2, 3, 4]
    assert parse_draws("3, 1,1") == [1, 3]
    for bad in ("4-0", "a", "-1", "0-", "1.5", "0-99"):
        with pytest.raises(ParameterError, match="draws"):
            parse_draws(bad)
