"""``pneuma model``: the links, joints with limits, and every parameter with unit and source."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from pneuma.robot.model import pivot
from pneuma.robot.model._param import iter_params
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.robot.model.urdf import build_urdf


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the model as JSON")
    p.add_argument("--urdf", metavar="PATH", type=Path, help="write the URDF of the arm and forceps to PATH")


def describe(params: RobotParams = NOMINAL) -> dict[str, Any]:
    """The model as plain data: what ``pneuma model --json`` prints."""
    import io

    import yourdfpy

    urdf = yourdfpy.URDF.load(io.StringIO(build_urdf(params)), load_meshes=False)
    joints = []
    for name, j in urdf.joint_map.items():
        entry: dict[str, Any] = {"name": name, "type": j.type, "parent": j.parent, "child": j.child}
        if j.limit is not None and j.type != "fixed":
            entry["limits_rad"] = [j.limit.lower, j.limit.upper]
        if j.mimic is not None:
            entry["mimic"] = {"joint": j.mimic.joint, "multiplier": j.mimic.multiplier}
        joints.append(entry)
    pv = params.pivot
    return {
        "links": list(urdf.link_map),
        "joints": joints,
        "actuated_joints": list(urdf.actuated_joint_names),
        "default_rcm_m": [float(v) for v in pivot.default_rcm(params)],
        "pivot_limits": {
            "yaw_rad": list(pv.yaw_range_rad),
            "pitch_rad": list(pv.pitch_range_rad),
            "depth_m": list(pv.depth_range_m),
            "roll_rad": list(pv.roll_range_rad),
            "cone_half_angle_rad": pv.cone_half_angle_rad,
        },
        "parameters": [
            {"name": f"{r.group}.{r.name}", "value": r.value, "unit": r.unit, "source": r.source}
            for r in iter_params(params)
        ],
    }


def _value_text(value: Any, unit: str) -> str:
    if isinstance(value, tuple):
        if unit == "rad":
            return "(" + ", ".join(f"{math.degrees(v):.4g}" for v in value) + ") deg"
        return "(" + ", ".join(f"{v:.4g}" for v in value) + f") {unit}"
    if unit == "rad":
        return f"{math.degrees(value):.4g} deg"
    return f"{value:.4g} {unit}"


def run(args: argparse.Namespace) -> int:
    if args.urdf is not None:
        args.urdf.write_text(build_urdf())
        print(f"wrote {args.urdf}")
        return 0
    model = describe()
    if args.json:
        print(json.dumps(model, indent=2))
        return 0
    print("Pneuma arm with wrist forceps (frames: base z up, y forward; quaternions wxyz)\n")
    print("links: " + ", ".join(model["links"]))
    print("\njoints:")
    for j in model["joints"]:
        extra = ""
        if "limits_rad" in j:
            lo, hi = j["limits_rad"]
            extra = f"  [{math.degrees(lo):7.1f}, {math.degrees(hi):7.1f}] deg"
        if "mimic" in j:
            extra += f"  mimics {j['mimic']['joint']} x {j['mimic']['multiplier']:g}"
        print(f"  {j['name']:<16} {j['type']:<9} {j['parent']} -> {j['child']}{extra}")
    rcm = model["default_rcm_m"]
    print(f"\ndefault RCM: [{rcm[0]:.4f}, {rcm[1]:.4f}, {rcm[2]:.4f}] m in base")
    print("\nparameters:")
    width = max(len(p["name"]) for p in model["parameters"])
    for p in model["parameters"]:
        print(f"  {p['name']:<{width}}  {_value_text(p['value'], p['unit']):<28} {p['source']}")
    return 0
