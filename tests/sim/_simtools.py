"""Helpers shared by the simulator tests: kernel tables, a rest state and chamber volumes."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.sim import kernel
from pneuma.sim import layout as lay
from pneuma.sim.plant import Plant
from pneuma.sim.world import Environment, Mismatch

F64 = NDArray[np.float64]
DT_S = 50e-6
"""The plant's default integration step."""
CENTRE_V = NOMINAL.pneumatics.valve.centre_v


def tables(env: Environment | None = None, params: RobotParams = NOMINAL) -> tuple[F64, F64]:
    """Fresh kernel tables (P, G) of ``params`` in ``env``."""
    return lay.build_tables(params, Environment() if env is None else env)


def rest_state(params: RobotParams = NOMINAL) -> F64:
    """The plant's reset state: nominal pivot pose, chambers at mid pressure, spools centred."""
    plant = Plant(nominal=params, mismatch=Mismatch(scale=0.0), noise=False)
    return plant.S.copy()


def block(P: F64, S: F64, dofs: range | list[int] | None = None) -> None:
    """Hold the given DOFs (default: all) where they are: both limits at the current position."""
    idx = list(range(lay.N_ACT)) if dofs is None else list(dofs)
    P[idx, lay.K_PMIN] = S[kernel.POS, idx]
    P[idx, lay.K_PMAX] = S[kernel.POS, idx]


def volumes(P: F64, S: F64) -> F64:
    """(11, 2) chamber volumes V_a = V_dead + A_a y, V_b = V_dead + A_b (stroke - y), m^3."""
    out = np.empty((lay.N_ACT, 2))
    for i in range(lay.N_ACT):
        y, _ = kernel.transmission(P, i, float(S[kernel.POS, i]))
        out[i, 0] = P[i, lay.K_VDA] + P[i, lay.K_AA] * y
        out[i, 1] = P[i, lay.K_VDB] + P[i, lay.K_AB] * (P[i, lay.K_STROKE] - y)
    return out


def pressures(S: F64) -> F64:
    """(11, 2) absolute chamber pressures [a, b]."""
    return np.stack([S[kernel.PA], S[kernel.PB]], 1)


def integrate(
    S: F64,
    P: F64,
    G: F64,
    spool: F64 | float,
    n_steps: int,
    ext: F64 | None = None,
    dt: float = DT_S,
    truth: F64 | None = None,
) -> F64:
    """Advance S in place by ``n_steps`` kernel steps; returns the truth vector."""
    u = np.broadcast_to(np.asarray(spool, dtype=float), (lay.N_ACT,)).copy()
    e = np.zeros(lay.N_ACT) if ext is None else np.asarray(ext, dtype=float)
    t = np.zeros(kernel.N_TRUTH) if truth is None else truth
    kernel.integrate(S, P, G, u, e, 0.0, n_steps, dt, t)
    return t


def centre() -> F64:
    """All eleven valves at their centre voltage."""
    return np.full(lay.N_ACT, CENTRE_V)
