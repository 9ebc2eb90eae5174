"""The arm's links in the scene moved from the joint values directly: each joint's frame is its fixed
origin then its motion (a rotation about its axis, or a translation along it), as yourdfpy computes it
(``URDF._forward_kinematics_joint``: ``origin @ rotation_matrix(q, axis)``; a mimic joint's ``q`` is
``multiplier * q_master + offset``). viser's ``ViserUrdf.update_cfg`` gets the same poses through
yourdfpy's whole scene graph and a rotation-matrix-to-quaternion per joint; the scene calls this 40
times a second, and that was the console's largest cost with a page open (docs/console.md, "Fan-out").

Quaternions are ``wxyz``, Hamilton convention, as viser's. The frames are ``ViserUrdf``'s own
(private ``_joint_frames``, ``_joint_map_values``, ``_scale``; viser pinned <1.2 in pyproject.toml).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser.transforms as tf
import yourdfpy
from viser.extras import ViserUrdf


def quat_mul(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> tuple[float, ...]:
    """Hamilton product a * b of two ``wxyz`` quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@dataclass(frozen=True)
class JointMotion:
    """One joint's frame: fixed origin (``wxyz``, position) and how its value moves it."""

    kind: str
    """``revolute`` (also continuous), ``prismatic`` or ``fixed`` (any other type: the origin alone)."""
    origin_wxyz: tuple[float, float, float, float]
    origin_m: tuple[float, float, float]
    axis: tuple[float, float, float]
    """Unit axis in the joint's origin frame."""
    index: int
    """Index of its value in the actuated configuration (-1: none)."""
    multiplier: float = 1.0
    offset: float = 0.0

    def pose(self, cfg: np.ndarray, scale: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(wxyz, position) of the child frame in the parent's, for the configuration ``cfg``."""
        q = (float(cfg[self.index]) if self.index >= 0 else 0.0) * self.multiplier + self.offset
        ox, oy, oz = self.origin_m
        if self.kind == "revolute":
            s = math.sin(q / 2.0)
            rot = (math.cos(q / 2.0), self.axis[0] * s, self.axis[1] * s, self.axis[2] * s)
            return quat_mul(self.origin_wxyz, rot), (ox * scale, oy * scale, oz * scale)
        if self.kind == "prismatic":
            R = tf.SO3(np.array(self.origin_wxyz)).as_matrix()
            d = R @ (np.array(self.axis) * q)
            return self.origin_wxyz, ((ox + d[0]) * scale, (oy + d[1]) * scale, (oz + d[2]) * scale)
        return self.origin_wxyz, (ox * scale, oy * scale, oz * scale)


class UrdfPoser:
    """Moves a :class:`ViserUrdf`'s joint frames to a configuration (its actuated joints' order)."""

    def __init__(self, vu: ViserUrdf) -> None:
        urdf: yourdfpy.URDF = vu._urdf
        names = list(urdf.actuated_joint_names)
        self.frames = list(vu._joint_frames)
        self.scale = float(vu._scale)
        self.motions: list[JointMotion] = []
        for joint in vu._joint_map_values:
            origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
            wxyz = tuple(float(x) for x in tf.SO3.from_matrix(origin[:3, :3]).wxyz)
            axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            axis = axis / np.linalg.norm(axis)
            kind = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}.get(
                joint.type, "fixed"
            )
            mult, off, index = 1.0, 0.0, names.index(joint.name) if joint.name in names else -1
            if joint.mimic is not None:
                mult, off = float(joint.mimic.multiplier), float(joint.mimic.offset)
                index = names.index(joint.mimic.joint) if joint.mimic.joint in names else -1
                if index < 0:
                    mult = 0.0  # yourdfpy: a mimic of a joint that is not actuated is (0 + offset)
            self.motions.append(
                JointMotion(kind, wxyz, tuple(float(x) for x in origin[:3, 3]), tuple(axis), index, mult, off)  # type: ignore[arg-type]
            )

        self._last: list[tuple[tuple[float, ...], tuple[float, ...]] | None] = [None] * len(self.frames)

    def poses(self, cfg: np.ndarray) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        return [m.pose(cfg, self.scale) for m in self.motions]

    def update(self, cfg: np.ndarray) -> None:
        """Set each joint frame's pose where it changed (a revolute joint's position never does)."""
        for i, (frame, pose) in enumerate(zip(self.frames, self.poses(cfg), strict=True)):
            last = self._last[i]
            if last is None or pose[0] != last[0]:
                frame.wxyz = np.asarray(pose[0])
            if last is None or pose[1] != last[1]:
                frame.position = np.asarray(pose[1])
            self._last[i] = pose
