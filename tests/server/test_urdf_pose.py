"""The scene's link poses (server/urdf_pose.py) are viser's ``ViserUrdf.update_cfg`` poses, joint
by joint, for the robot's own URDF (a mimic joint among them), and only changed ones are sent."""

from __future__ import annotations

import io

import numpy as np
import viser
import yourdfpy
from pneuma.robot.model.urdf import build_urdf
from pneuma.server.urdf_pose import UrdfPoser
from viser.extras import ViserUrdf


def test_poses_match_viser_urdf(server: viser.ViserServer) -> None:
    urdf = yourdfpy.URDF.load(io.StringIO(build_urdf()))
    assert any(j.mimic is not None for j in urdf.robot.joints), "the test needs a mimic joint"
    vu = ViserUrdf(server, urdf, root_node_name="/robot")
    poser = UrdfPoser(vu)
    n = len(vu.get_actuated_joint_names())
    rng = np.random.default_rng(7)
    for _ in range(30):
        cfg = rng.uniform(-2.0, 2.0, n)
        vu.update_cfg(cfg)
        for frame, (wxyz, pos) in zip(vu._joint_frames, poser.poses(cfg), strict=True):
            q = np.array(wxyz)
            sign = 1.0 if np.dot(q, frame.wxyz) >= 0 else -1.0  # q and -q are one rotation
            np.testing.assert_allclose(sign * q, frame.wxyz, atol=1e-9)
            np.testing.assert_allclose(pos, frame.position, atol=1e-12)


def test_update_sets_the_frames_and_skips_unchanged(server: viser.ViserServer) -> None:
    vu = ViserUrdf(server, yourdfpy.URDF.load(io.StringIO(build_urdf())), root_node_name="/robot")
    poser = UrdfPoser(vu)
    cfg = np.linspace(-0.5, 0.5, len(vu.get_actuated_joint_names()))
    poser.update(cfg)
    for frame, (wxyz, pos) in zip(vu._joint_frames, poser.poses(cfg), strict=True):
        np.testing.assert_allclose(frame.wxyz, wxyz, atol=1e-12)
        np.testing.assert_allclose(frame.position, pos, atol=1e-12)
    buffer = server._websock_server._broadcast_buffer
    before = buffer.message_counter
    poser.update(cfg)  # nothing moved: nothing sent
    assert buffer.message_counter == before
    moved = cfg.copy()
    moved[0] += 0.1
    poser.update(moved)
    assert buffer.message_counter > before
