"""The forces of the abdominal wall and of a guiding hand on the arm (pneuma.sim.kernel.arm_external),
compiled from the model's scalar kinematics (robot.model.arm.frames_core): the same joint torques
as the model's forward kinematics and point Jacobian give, J^T f, at any pose."""

from __future__ import annotations

import numpy as np
import pytest
from pneuma.robot.model import arm as am
from pneuma.robot.model.params import NOMINAL
from pneuma.sim import kernel
from pneuma.sim.plant import HAND_DAMPING_N_S_PER_M, Plant
from pneuma.sim.world import AbdominalWall, Environment

GEO = NOMINAL.arm.geometry
GEOMETRY = np.array([GEO.L1_m, GEO.L2_m, GEO.l2_m, GEO.Lt_m])
WALL_K = 500.0


def _poses(n: int = 100) -> np.ndarray:
    lim = NOMINAL.arm.limits
    return np.random.default_rng(7).uniform(lim.q_min_rad, lim.q_max_rad, (n, 6))


def _reference(q, qd, force, guiding, rcm, grip_m=0.0):
    """J^T f from the model's forward kinematics and point Jacobian (numpy); the hand holds the
    shaft ``grip_m`` behind the tip."""
    pose = am.forward(q)
    tau = np.zeros(6)
    if guiding:
        J = am.point_jacobian(pose, pose.p_base_tip - grip_m * pose.R_base_tip[:, 1])
        tau += J.T @ (force - HAND_DAMPING_N_S_PER_M * (J @ qd))
    axis = pose.R_base_tip[:, 1]
    closest = pose.p_base_tip + float(np.dot(rcm - pose.p_base_tip, axis)) * axis
    wall = WALL_K * (rcm - closest)
    tau += am.point_jacobian(pose, closest).T @ wall
    return tau, wall


def test_frames_core_is_the_forward_kinematics() -> None:
    out = np.zeros((am.FRAME_ROWS, 3))
    for q in _poses():
        am.frames_core(*q, *GEOMETRY, out)
        pose = am.forward(q)
        axes = np.einsum("kij,kj->ki", pose.R_base_joint, am._JOINT_AXES)
        np.testing.assert_allclose(out[:6], axes, atol=1e-14)
        np.testing.assert_allclose(out[6], pose.p_base_elbow, atol=1e-14)
        np.testing.assert_allclose(out[7], pose.p_base_wrist, atol=1e-14)
        np.testing.assert_allclose(out[8], pose.p_base_tip, atol=1e-14)
        np.testing.assert_allclose(out[9], pose.R_base_tip[:, 1], atol=1e-14)


@pytest.mark.parametrize(("guiding", "grip_m"), [(False, 0.0), (True, 0.0), (True, 0.35)])
def test_wall_and_hand_torques_are_j_transpose_f(guiding: bool, grip_m: float) -> None:
    rng = np.random.default_rng(3)
    S = np.zeros((6, 11))
    frames = np.zeros((am.FRAME_ROWS, 3))
    for q in _poses():
        qd = rng.normal(0.0, 0.5, 6)
        force = rng.normal(0.0, 2.0, 3)
        rcm = am.forward(q).p_base_tip + rng.normal(0.0, 0.02, 3)
        S[0, :6], S[1, :6] = q, qd
        ext, wall = np.full(11, 7.0), np.zeros(3)
        kernel.arm_external(
            S, GEOMETRY, force, HAND_DAMPING_N_S_PER_M, grip_m, guiding, True, rcm, WALL_K, frames, ext, wall
        )
        tau, wall_ref = _reference(q, qd, force, guiding, rcm, grip_m)
        np.testing.assert_allclose(ext[:6], tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(wall, wall_ref, rtol=1e-12, atol=1e-12)
        assert np.all(ext[6:] == 7.0)  # the other actuators' entries are not the arm's


def test_the_plant_applies_the_wall_once_a_trocar_is_placed() -> None:
    """A plant with the wall at a point off the shaft: the shaft is pulled toward it (a force
    pointing from the shaft's closest point to the RCM) and the joints feel J^T of that force."""
    plant = Plant(mismatch=None, noise=False)
    q = plant.S[kernel.POS, :6].copy()
    rcm = am.forward(q, plant.params.arm).p_base_tip + np.array([0.01, 0.0, 0.0])
    plant.set_environment(Environment(abdominal_wall=AbdominalWall(enabled=True, rcm_m=tuple(rcm))))
    plant.step(np.full(11, 5.0))
    wall = plant.truth().wall_force_n
    assert np.linalg.norm(wall) > 0.0
    assert float(np.dot(wall, [1.0, 0.0, 0.0])) > 0.0
