"""The compiled pneumatic pieces of the plant's kernel: ISO 6358 orifice flow through a valve port and
the chamber pressure update (polytropic, with volume change), as :mod:`pneuma.sim.kernel` uses them."""

from __future__ import annotations

import math

import numba

_jit = numba.njit(cache=True, fastmath=False, error_model="numpy")
"""How every kernel function is compiled: cached, no fast-math, numpy's error semantics."""


@_jit
def orifice(
    C: float, b: float, r_lam: float, rho0: float, p_up: float, p_dn: float
) -> tuple[float, float, float]:
    """ISO 6358 mass flow from p_up to p_dn (p_up >= p_dn) and its partial derivatives.

    Returns (m_dot, d m_dot / d p_dn, d m_dot / d p_up), kg/s and kg/(s Pa).
    """
    k = C * rho0
    r = p_dn / p_up
    if r <= b:
        return k * p_up, 0.0, k
    if r < r_lam:
        x = (r - b) / (1.0 - b)
        phi = math.sqrt(1.0 - x * x)
        dphi = -x / ((1.0 - b) * phi)
    else:
        # Laminar region: linear in (1 - r) from the subsonic value at r_lam down to zero at r = 1.
        x = (r_lam - b) / (1.0 - b)
        phi_l = math.sqrt(1.0 - x * x)
        phi = phi_l * (1.0 - r) / (1.0 - r_lam)
        dphi = -phi_l / (1.0 - r_lam)
    m = k * p_up * phi
    return m, k * dphi, k * (phi - r * dphi)


@_jit
def port_flow(
    C: float, b: float, r_lam: float, rho0: float, p_src: float, p_ch: float
) -> tuple[float, float]:
    """Net mass flow into a chamber at p_ch through an orifice from p_src, and d/dp_ch."""
    if C <= 0.0:
        return 0.0, 0.0
    if p_src >= p_ch:
        m, d_dn, _ = orifice(C, b, r_lam, rho0, p_src, p_ch)
        return m, d_dn
    m, _, d_up = orifice(C, b, r_lam, rho0, p_ch, p_src)
    return -m, -d_up


@_jit
def chamber_update(
    p: float, V: float, dV: float, m_net: float, dm_dp: float, nRT: float, n: float, dt: float
) -> float:
    """One step of dp/dt = n R T / V m_net - n p dV / V: trapezoidal, linearised in p.

    p+ = p + dt f / (1 - dt/2 df/dp), with df/dp <= 0 kept (the flow's own stiffness); its fixed
    point is f = 0 whatever the step, so the settled pressure carries no step-size bias.
    """
    f = nRT / V * m_net - n * p * dV / V
    dfdp = nRT / V * dm_dp - n * dV / V
    if dfdp > 0.0:
        dfdp = 0.0
    return p + dt * f / (1.0 - 0.5 * dt * dfdp)
