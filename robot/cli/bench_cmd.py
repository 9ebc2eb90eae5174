"""``pneuma bench``: the project's benchmarks (medians over repeats; these machines are noisy)."""

from __future__ import annotations

import argparse
import json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", choices=["sim"], help="what to measure: sim = the plant simulator")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--repeats", type=int, default=5, help="timed repeats (median reported)")


def run(args: argparse.Namespace) -> int:
    from pneuma.sim import bench

    if args.repeats < 1:
        raise SystemExit("pneuma bench: --repeats must be at least 1")
    result = bench.run(repeats=args.repeats, progress=bench.main_progress)
    if args.json:
        print(json.dumps(result.as_dict(), indent=2))
        return 0
    print(
        f"sim_rtf   {result.sim_rtf:8.1f} x real time (median of {len(result.rtf_samples)}; "
        "whole robot, 11 actuators, sensors every 1 ms tick)"
    )
    print(f"step_us   {result.step_us:8.2f} us per {result.dt_s * 1e6:.0f} us kernel step")
    print(
        f"bias_kpa  {result.bias_kpa:8.5f} kPa settled, against a 1 us reference "
        f"(fill transient {result.fill_transient_kpa:.3f} kPa)"
    )
    return 0
