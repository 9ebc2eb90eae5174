"""URDF of the arm with the wrist forceps, generated from the nominal parameters.

Root link ``base`` is the frame RCM positions are given in; ``tool_tip`` is the forceps tip with the
shaft along its +y axis. Actuated joints, in order: q0..q5 (the arm, seed 002 eq. (1)-(2)), then
``forceps_phi1``, ``forceps_phi_gL``, ``forceps_phi_gR`` (the forceps' mechanical angles phi of
seed 000 eq. (1); the motion angles q map to them by J_link). The timing pulley that keeps q2
absolute (seed 002 section 2.1) is the joint ``q2_pulley``, a mimic of q1 with multiplier -1.
Visuals are primitive shapes sized from the same parameters.
"""

from __future__ import annotations

import math
from xml.etree import ElementTree as ET

from pneuma.robot.model.params import NOMINAL, RobotParams

ARM_JOINTS = ("q0", "q1", "q2", "q3", "q4", "q5")
FORCEPS_JOINTS = ("forceps_phi1", "forceps_phi_gL", "forceps_phi_gR")

_COLOURS = {
    "arm": (0.52, 0.57, 0.64, 1.0),
    "drive": (0.25, 0.35, 0.55, 1.0),
    "shaft": (0.30, 0.31, 0.35, 1.0),
    "jaw": (0.85, 0.65, 0.2, 1.0),
}
"""Mid and dark greys, a blue and a gold: on the scene's white, lit by its lights, each still stands
out on a projector (which washes out light greys)."""


_Visual = tuple[str, dict[str, str], tuple[float, ...], tuple[float, ...], str]
"""(shape, geometry attributes, origin xyz, origin rpy, material)."""


def _fmt(*v: float) -> str:
    return " ".join(f"{x:.9g}" for x in v)


class _Builder:
    def __init__(self, name: str) -> None:
        self.root = ET.Element("robot", name=name)
        for key, rgba in _COLOURS.items():
            ET.SubElement(ET.SubElement(self.root, "material", name=key), "color", rgba=_fmt(*rgba))

    def link(self, name: str, visuals: list[_Visual] | None = None) -> None:
        el = ET.SubElement(self.root, "link", name=name)
        for shape, attrs, xyz, rpy, material in visuals or []:
            vis = ET.SubElement(el, "visual")
            ET.SubElement(vis, "origin", xyz=_fmt(*xyz), rpy=_fmt(*rpy))
            ET.SubElement(ET.SubElement(vis, "geometry"), shape, attrib=attrs)
            ET.SubElement(vis, "material", name=material)

    def joint(
        self,
        name: str,
        kind: str,
        parent: str,
        child: str,
        xyz: tuple[float, ...],
        axis: tuple[float, ...] | None = None,
        limits: tuple[float, float] | None = None,
        mimic: tuple[str, float] | None = None,
        velocity: float = 1.0,
    ) -> None:
        el = ET.SubElement(self.root, "joint", name=name, type=kind)
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        ET.SubElement(el, "origin", xyz=_fmt(*xyz), rpy="0 0 0")
        if axis is not None:
            ET.SubElement(el, "axis", xyz=_fmt(*axis))
        if limits is not None:
            ET.SubElement(
                el,
                "limit",
                lower=_fmt(limits[0]),
                upper=_fmt(limits[1]),
                effort="10",
                velocity=_fmt(velocity),
            )
        if mimic is not None:
            ET.SubElement(el, "mimic", joint=mimic[0], multiplier=_fmt(mimic[1]), offset="0")


def _rod_along_y(length: float, radius: float, start: tuple[float, float, float], material: str) -> _Visual:
    """A cylinder from ``start`` along +y (URDF cylinders run along z: rotate -90 deg about x)."""
    centre = (start[0], start[1] + length / 2.0, start[2])
    return (
        "cylinder",
        {"radius": _fmt(radius), "length": _fmt(length)},
        centre,
        (-math.pi / 2, 0.0, 0.0),
        material,
    )


def build_urdf(params: RobotParams = NOMINAL) -> str:
    """The URDF text of the arm and forceps for ``params``."""
    g = params.arm.geometry
    lim = params.arm.limits
    fp = params.forceps
    b = _Builder("pneuma_arm")
    shaft_len = g.Lt_m - fp.l1_m - fp.l2_m

    b.link("base", [("box", {"size": _fmt(0.12, 0.12, 0.10)}, (0, 0, 0.05), (0, 0, 0), "drive")])
    b.link("yaw_link", [("cylinder", {"radius": "0.045", "length": "0.06"}, (0, 0, 0), (0, 0, 0), "drive")])
    b.link("upper_arm", [_rod_along_y(g.L1_m, 0.02, (0, 0, 0), "arm")])
    b.link(
        "elbow_pulley",
        [("cylinder", {"radius": _fmt(g.l2_m), "length": "0.04"}, (0, 0, 0), (0, math.pi / 2, 0), "drive")],
    )
    b.link("forearm", [_rod_along_y(g.L2_m, 0.018, (0, 0, -g.l2_m), "arm")])
    b.link("wrist_roll", [("sphere", {"radius": "0.025"}, (0, 0, 0), (0, 0, 0), "drive")])
    b.link("wrist_pitch", [("box", {"size": _fmt(0.04, 0.04, 0.04)}, (0, 0, 0), (0, 0, 0), "drive")])
    b.link(
        "instrument",
        [
            _rod_along_y(0.10, 0.02, (0, 0, 0), "drive"),
            _rod_along_y(shaft_len - 0.10, 0.004, (0, 0.10, 0), "shaft"),
        ],
    )
    b.link("tool_tip")
    b.link("forceps_link1", [_rod_along_y(fp.l1_m, 0.004, (0, 0, 0), "shaft")])
    for side, dx in (("left", 0.0015), ("right", -0.0015)):
        b.link(
            f"forceps_jaw_{side}",
            [("box", {"size": _fmt(0.0025, fp.l2_m, 0.003)}, (dx, fp.l2_m / 2, 0), (0, 0, 0), "jaw")],
        )

    def lims(i: int) -> tuple[float, float]:
        return (lim.q_min_rad[i], lim.q_max_rad[i])

    X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    v = lim.qd_max_rad_s
    b.joint("q0", "revolute", "base", "yaw_link", (0, 0, 0), Z, lims(0), velocity=v[0])
    b.joint("q1", "revolute", "yaw_link", "upper_arm", (0, 0, 0), X, lims(1), velocity=v[1])
    b.joint(
        "q2_pulley",
        "revolute",
        "upper_arm",
        "elbow_pulley",
        (0, g.L1_m, 0),
        X,
        (-lim.q_max_rad[1], -lim.q_min_rad[1]),
        mimic=("q1", -1.0),
    )
    b.joint("q2", "revolute", "elbow_pulley", "forearm", (0, 0, 0), X, lims(2), velocity=v[2])
    b.joint("q3", "revolute", "forearm", "wrist_roll", (0, g.L2_m, -g.l2_m), Y, lims(3), velocity=v[3])
    b.joint("q4", "revolute", "wrist_roll", "wrist_pitch", (0, 0, 0), X, lims(4), velocity=v[4])
    b.joint("q5", "revolute", "wrist_pitch", "instrument", (0, 0, 0), Y, lims(5), velocity=v[5])
    b.joint("tool_tip_mount", "fixed", "instrument", "tool_tip", (0, g.Lt_m, 0))
    b.joint(
        "forceps_phi1",
        "revolute",
        "instrument",
        "forceps_link1",
        (0, shaft_len, 0),
        X,
        (fp.q_min_rad[0], fp.q_max_rad[0]),
    )
    # Finger angles phi_g = q2 +/- q3/2 (J_link inverse): the range of q2 widened by half of q3.
    half_open = fp.q_max_rad[2] / 2
    jaw_lims = (fp.q_min_rad[1] - half_open, fp.q_max_rad[1] + half_open)
    b.joint("forceps_phi_gL", "revolute", "forceps_link1", "forceps_jaw_left", (0, fp.l1_m, 0), Z, jaw_lims)
    b.joint("forceps_phi_gR", "revolute", "forceps_link1", "forceps_jaw_right", (0, fp.l1_m, 0), Z, jaw_lims)
    ET.indent(b.root)
    return '<?xml version="1.0"?>\n' + ET.tostring(b.root, encoding="unicode") + "\n"
