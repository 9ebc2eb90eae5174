"""The fan-out bench's own parts: a page client counts a window as a scene update when it sets a
node's pose (the windows made as viser makes them), and the report is strict JSON and a table."""

from __future__ import annotations

import json
import math

import viser._messages as vm
import zstandard
from pneuma.server.bench_fanout import FanoutBench, Phase, table
from pneuma.server.fanout import encode
from pneuma.server.page_load import PageClient, scene_moves


def test_a_window_that_sets_a_pose_is_a_scene_update_and_one_that_does_not_is_not() -> None:
    zstd = zstandard.ZstdDecompressor()
    moved = encode([vm.SetPositionMessage("/robot/q0", (0.1, 0.2, 0.3))])
    turned = encode([vm.SetOrientationMessage("/robot/q1", (1.0, 0.0, 0.0, 0.0))])
    other = encode([vm.ReplayDoneMessage()])
    assert scene_moves(moved, zstd) and scene_moves(turned, zstd)
    assert not scene_moves(other, zstd)


def test_a_pages_rate_counts_the_updates_inside_the_window() -> None:
    page = PageClient("ws://x", "t")
    page.moves = [0.5, 1.0, 1.5, 2.0, 2.5, 3.5]
    assert math.isclose(page.rate_hz(1.0, 3.0), 4 / 2.0)  # 1.0, 1.5, 2.0, 2.5


def test_the_report_is_strict_json_and_says_what_missed_its_target() -> None:
    loaded = Phase(60.0, put_p50_ms=12.0, put_p99_ms=90.0, puts=500, operator_hz=40.0)
    loaded.monitor_hz_median, loaded.monitor_hz_min, loaded.monitor_hz_max = 30.0, 19.0, 31.0
    r = FanoutBench(50, 10.0, Phase(14.0), Phase(50.0, put_p50_ms=8.0, put_p99_ms=30.0), loaded, [4.0] * 3)
    out = json.loads(json.dumps(r.as_dict(), allow_nan=False))
    assert out["idle"]["put_p99_ms"] is None and out["put_p99_ratio"] == 3.0
    text = "\n".join(table(r))
    assert "19.0 least" in text and "x3.00 of alone (target 1.5)" in text and "target 5 %" in text
    alone_only = FanoutBench(0, 10.0, Phase(14.0), Phase(50.0), None, [4.0] * 3)
    assert json.loads(json.dumps(alone_only.as_dict(), allow_nan=False))["put_p99_ratio"] is None
    assert not any("monitor pages" in line for line in table(alone_only))
