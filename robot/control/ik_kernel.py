"""The inverse kinematics the pivot servo runs at 200 Hz, and the tool pose the snapshot reports
at the publishing rate, compiled (numba, cached on disk).

:func:`pneuma.robot.model.arm_ik.ik_core` (seed 002 eq. (3)-(10)) and the scalar functions it calls
are compiled as they stand, their calls to one another bound to the compiled forms: the same
statement as :func:`pneuma.robot.model.arm.inverse` runs, some 3 us a solve instead of some
400 us. A pose it does not solve (out of reach, past a limit, needing the fit of eq. (6)) goes to
:func:`pneuma.robot.model.pivot.solve`, which says why.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model import arm_frames, arm_ik
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.arm import IKResult
from pneuma.robot.model.params import ArmParams, RobotParams

F64 = NDArray[np.float64]

_jit = numba.njit(cache=True, fastmath=False, error_model="numpy")


def _bound(fn: Callable[..., Any], **compiled: Any) -> Callable[..., Any]:
    """``fn`` with the module-level names it calls bound to their compiled forms."""
    names = {**fn.__globals__, **compiled}
    out = types.FunctionType(fn.__code__, names, fn.__name__, fn.__defaults__, fn.__closure__)
    out.__qualname__, out.__module__, out.__doc__ = fn.__qualname__, fn.__module__, fn.__doc__
    return out


_frames = _jit(arm_frames.frames_core)
_tip_rotation = _jit(arm_frames.tip_rotation_core)
ik = _jit(
    _bound(
        arm_ik.ik_core,
        frames_core=_frames,
        wrap_core=_jit(arm_ik.wrap_core),
        planar_closed_form_core=_jit(arm_ik.planar_closed_form_core),
        planar_residual_core=_jit(arm_ik.planar_residual_core),
        wrist_solutions_core=_jit(arm_ik.wrist_solutions_core),
        orientation_error_core=_jit(_bound(arm_ik.orientation_error_core, tip_rotation_core=_tip_rotation)),
    )
)
_tip_pose = _jit(_bound(arm_frames.tip_pose_core, frames_core=_frames, tip_rotation_core=_tip_rotation))


def tip_pose(q_rad: F64, arm: ArmParams) -> tuple[F64, F64]:
    """The tip's position and orientation in ``base`` for joints ``q_rad`` (eq. (1)-(2)): what
    :func:`pneuma.robot.model.arm.forward` gives as ``p_base_tip``, ``R_base_tip``, compiled."""
    g = arm.geometry
    p, R = np.empty(3), np.empty((3, 3))
    q = np.ascontiguousarray(q_rad, dtype=np.float64)
    _tip_pose(q, g.L1_m, g.L2_m, g.l2_m, g.Lt_m, np.empty((arm_frames.FRAME_ROWS, 3)), p, R)
    return p, R


class PivotSolver:
    """:func:`pneuma.robot.model.pivot.solve` for one robot's parameters, compiled where it can be:
    scratch arrays and the limits kept, the compiled IK first."""

    def __init__(self, params: RobotParams) -> None:
        self.p = params
        g, lim = params.arm.geometry, params.arm.limits
        self._geometry = (g.L1_m, g.L2_m, g.l2_m, g.Lt_m)
        self._lo = np.asarray(lim.q_min_rad, dtype=np.float64)
        self._hi = np.asarray(lim.q_max_rad, dtype=np.float64)
        self._planar = np.empty((2, 2))
        self._frames = np.empty((arm_frames.FRAME_ROWS, 3))

    def solve(self, p_base_rcm: F64, pivot: pv.PivotPose, q_seed: F64) -> pv.PivotSolution:
        """Arm joints for a pivot pose about the RCM (eq. (14)-(17), then eq. (3)-(10)), seeded at
        ``q_seed``: the same solution as :func:`pneuma.robot.model.pivot.solve`."""
        p_tip, R_tip = pv.tip_pose(p_base_rcm, pivot)
        q = np.empty(6)
        seed = np.ascontiguousarray(q_seed, dtype=np.float64)
        status, err_m, ang_rad, _, _ = ik(
            p_tip, R_tip, *self._geometry, self._lo, self._hi, seed, self._planar, False, self._frames, q
        )
        if status != arm_ik.IK_VALID or ang_rad > arm_ik.IK_ORIENTATION_TOLERANCE_RAD:
            return pv.solve(p_base_rcm, pivot, self.p, q_seed=seed)  # with the reason
        result = IKResult(
            joints_rad=q, residual_m=err_m, orientation_residual_rad=ang_rad, reachable=True, reason=""
        )
        return pv.PivotSolution(pivot=pivot, ik=result, p_base_tip=p_tip, R_base_tip=R_tip)


_warm = False


def warm_up() -> None:
    """Load (or compile) the IK and the tool pose once per process, before a control loop runs (see
    :func:`pneuma.robot.control.kernels.warm_up`)."""
    global _warm
    if _warm:
        return
    v6 = np.zeros(6)
    ik(
        np.zeros(3),
        np.eye(3),
        0.3,
        0.3,
        0.03,
        0.3,
        v6 - 1,
        v6 + 1,
        v6,
        np.empty((2, 2)),
        False,
        np.empty((10, 3)),
        np.empty(6),
    )
    _tip_pose(v6, 0.3, 0.3, 0.03, 0.3, np.empty((10, 3)), np.empty(3), np.empty((3, 3)))
    _warm = True
