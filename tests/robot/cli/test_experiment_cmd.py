"""``pneuma experiment``: the listing, the JSON contract, the plot, and refusals."""

from __future__ import annotations

import json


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
