"""The pivot servo's compiled inverse kinematics gives the solution the model's ``inverse`` gives
(seed 002 eq. (3)-(10)), and hands the poses it does not solve to the model, reason and all."""

from __future__ import annotations

import numpy as np
from pneuma.robot.control.ik_kernel import PivotSolver, ik
from pneuma.robot.model import arm as am
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.arm_ik import IK_ORIENTATION_TOLERANCE_RAD, IK_VALID
from pneuma.robot.model.params import NOMINAL

RCM = pv.default_rcm()
Q_NOMINAL = np.array(NOMINAL.pivot.nominal_joints_rad)
LIM = NOMINAL.pivot


def random_pivot(rng: np.random.Generator, margin: float) -> pv.PivotPose:
    """A pivot pose drawn from the pivot box widened by ``margin`` (a share of each range)."""
    ranges = (LIM.yaw_range_rad, LIM.pitch_range_rad, LIM.depth_range_m, LIM.roll_range_rad)
    v = [rng.uniform(lo - margin * (hi - lo), hi + margin * (hi - lo)) for lo, hi in ranges]
    return pv.PivotPose(*v)


def test_compiled_solutions_are_the_models_at_random_pivot_poses() -> None:
    """At 400 random pivot poses in and around the pivot box, seeded near and far: reachable
    exactly when the model's solution is, the same joints (1e-12 rad), the same residuals."""
    rng = np.random.default_rng(12)
    solver = PivotSolver(NOMINAL)
    reachable = 0
    for k in range(400):
        pivot = random_pivot(rng, 0.3)
        seed = Q_NOMINAL + rng.normal(0.0, 0.05 if k % 2 else 0.5, 6)
        want = pv.solve(RCM, pivot, NOMINAL, q_seed=seed)
        got = solver.solve(RCM, pivot, seed)
        assert got.ik.reachable == want.ik.reachable, (pivot, want.ik.reason, got.ik.reason)
        assert got.ik.reason == want.ik.reason
        np.testing.assert_allclose(got.p_base_tip, want.p_base_tip, rtol=0, atol=0)
        if want.ik.reachable:
            reachable += 1
            np.testing.assert_allclose(got.ik.joints_rad, want.ik.joints_rad, rtol=0, atol=1e-12)
            assert abs(got.ik.residual_m - want.ik.residual_m) < 1e-12
            assert abs(got.ik.orientation_residual_rad - want.ik.orientation_residual_rad) < 1e-9
    assert reachable > 200  # most of the box is reachable: the compiled path was exercised


def test_compiled_ik_agrees_with_inverse_at_random_arm_poses() -> None:
    """At 600 random arm poses (joints in and past their limits, the tip target moved off the pose
    for a quarter of them), seeded near and far: a solution is valid for the compiled IK exactly
    when ``inverse`` finds it reachable, with the same joints (1e-12 rad)."""
    rng = np.random.default_rng(3)
    lim, g = NOMINAL.arm.limits, NOMINAL.arm.geometry
    lo, hi = np.asarray(lim.q_min_rad), np.asarray(lim.q_max_rad)
    planar, frames, q = np.empty((2, 2)), np.empty((10, 3)), np.empty(6)
    valid = 0
    for k in range(600):
        q_pose = rng.uniform(lo - 0.3, hi + 0.3)
        pose = am.forward(q_pose)
        p_tip = pose.p_base_tip + (rng.normal(0.0, 0.05, 3) if k % 4 == 0 else 0.0)
        seed = q_pose + rng.normal(0.0, 0.05 if k % 2 else 0.5, 6)
        want = am.inverse(p_tip, pose.R_base_tip, q_seed=seed)
        status, err_m, ang_rad, _, _ = ik(
            p_tip, pose.R_base_tip, g.L1_m, g.L2_m, g.l2_m, g.Lt_m, lo, hi, seed, planar, False, frames, q
        )
        ok = status == IK_VALID and ang_rad <= IK_ORIENTATION_TOLERANCE_RAD
        assert ok == want.reachable, (q_pose, want.reason)
        if ok:
            valid += 1
            np.testing.assert_allclose(q, want.joints_rad, rtol=0, atol=1e-12)
            assert abs(err_m - want.residual_m) < 1e-12
    assert valid > 150


def test_a_pose_out_of_reach_is_refused_with_the_models_reason() -> None:
    """A depth far past the arm's reach: not reachable, and the reason says the reach."""
    pivot = pv.PivotPose(0.0, 0.0, 2.0, 0.0)
    got = PivotSolver(NOMINAL).solve(RCM, pivot, Q_NOMINAL)
    assert not got.ik.reachable
    assert "reach" in got.ik.reason
