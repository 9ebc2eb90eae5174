"""``pneuma ik``: the arm's joints for a pivot pose (yaw, pitch, depth, roll) about an RCM."""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np
from pneuma.robot.cli.common import finite_float
from pneuma.robot.model import pivot


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--rcm",
        nargs=3,
        type=finite_float,
        required=True,
        metavar=("X", "Y", "Z"),
        help="RCM position in base, metres",
    )
    p.add_argument(
        "--pivot",
        nargs=4,
        type=finite_float,
        required=True,
        metavar=("YAW", "PITCH", "DEPTH", "ROLL"),
        help="pivot pose: yaw and pitch (rad), insertion depth (m), roll (rad)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    rcm = np.array(args.rcm)
    pose = pivot.PivotPose.from_array(args.pivot)
    sol = pivot.solve(rcm, pose)
    result = {
        "joints": [float(v) for v in sol.ik.joints_rad],
        "tip_position_m": [float(v) for v in sol.p_base_tip],
        "residual_m": sol.ik.residual_m,
        "reachable": sol.reachable,
    }
    if not sol.reachable:
        result["reason"] = sol.reason
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        names = ("q0", "q1", "q2", "q3", "q4", "q5")
        for n, v in zip(names, sol.ik.joints_rad, strict=True):
            print(f"{n} = {v: .6f} rad  ({math.degrees(v): 8.3f} deg)")
        tip = sol.p_base_tip
        print(f"tip = [{tip[0]:.5f}, {tip[1]:.5f}, {tip[2]:.5f}] m, residual {sol.ik.residual_m:.2e} m")
    if not sol.reachable:
        print(f"pneuma ik: unreachable: {sol.reason}", file=sys.stderr)
        return 1
    return 0
