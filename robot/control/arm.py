"""Arm joint control (seed 002 section 3): for each joint a cascade of a position PD (Table 1)
with gravity feedforward (eq. (18)-(19)) giving the reference joint torque, eq. (11) turning it into
the cylinder's reference force where a cylinder drives the joint, and a force/torque PI (Table 1)
giving the valve voltage; for the yaw, the velocity compensation of eq. (23) and the variable PD
gain of eq. (27)-(28) from the inertia estimate of eq. (26)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control.actuation import arm_drive_effort, to_volts
from pneuma.robot.control.filters import PI, Differentiator
from pneuma.robot.model import arm as am
from pneuma.robot.model.params import NOMINAL, RobotParams
from pneuma.robot.model.params.pneumatics import Cylinder

F64 = NDArray[np.float64]
PI_LIMIT_V = 4.0
FRICTION_DEADBAND_RAD_S = 0.005
"""Below this reference speed the Coulomb feedforward is off (a joint meant to be still)."""


@dataclass(frozen=True)
class YawInertiaModel:
    """The parameters of eq. (26) the variable gain uses: Table 2, or fitted by the inertia
    estimation of section 4.1 (:mod:`pneuma.robot.control.inertia`)."""

    theta_kg_m2: tuple[float, ...]
    """(I0z, I1y, I1z, I1yz, I2y, I2z, I2yz)."""
    B_nm_s_per_rad: float

    @staticmethod
    def table2(params: RobotParams = NOMINAL) -> YawInertiaModel:
        return YawInertiaModel(
            tuple(am.yaw_inertia_vector(params.arm)), params.arm.yaw_inertia.B_nm_s_per_rad
        )

    def inertia(self, q1: float, q2: float) -> float:
        return float(am.yaw_inertia_regressor(q1, q2) @ np.asarray(self.theta_kg_m2))


def variable_yaw_gains(
    inertia_kg_m2: float, omega_n_rad_s: float, zeta: float, B: float
) -> tuple[float, float]:
    """Seed 002 eq. (27)-(28): K_pp = omega_n^2 I, K_pd = 2 sqrt(I K_pp) zeta - B."""
    Kpp = omega_n_rad_s**2 * inertia_kg_m2
    return Kpp, max(2.0 * math.sqrt(inertia_kg_m2 * Kpp) * zeta - B, 0.0)


class ArmController:
    """Six joint cascades; ``step`` maps encoder angles and pressures to six valve voltages."""

    def __init__(
        self,
        params: RobotParams = NOMINAL,
        dt_s: float = 1e-3,
        variable_yaw_gain: bool = True,
        inertia: YawInertiaModel | None = None,
        gravity_compensation: bool = True,
        with_instrument: bool = True,
        friction_compensation: bool = True,
    ) -> None:
        g = params.gains.arm
        self.p = params
        self.dt_s = dt_s
        self.Kpp = np.asarray(g.Kpp_nm_per_rad, dtype=float)
        self.Kpd = np.asarray(g.Kpd_nm_s_per_rad, dtype=float)
        self.effort_pi = PI(g.Kap_v_per_n, g.Kai_v_per_n_s, dt_s, 6, PI_LIMIT_V)
        self.velocity = Differentiator(g.velocity_filter_hz, dt_s, 6)
        self.variable_yaw_gain = variable_yaw_gain
        self.inertia = YawInertiaModel.table2(params) if inertia is None else inertia
        self.omega_n = 2.0 * math.pi * g.yaw_omega_n_hz
        self.zeta = g.yaw_zeta_1
        self.Kb = g.yaw_Kb_v_s_per_rad
        self.gravity_compensation = gravity_compensation
        self.with_instrument = with_instrument
        self.friction_compensation = friction_compensation
        dyn = params.dynamics.arm
        self.coulomb = np.asarray(dyn.coulomb_nm)
        self.viscous = np.asarray(dyn.viscous_nm_s_per_rad)
        self.viscous[0] = 0.0  # the yaw's B is inside the variable gain of eq. (28)
        pn = params.pneumatics.arm
        drives = params.arm.drives
        self._cranks = {1: drives.J1, 2: drives.J2, 4: drives.J4}
        self._is_cyl = [isinstance(a, Cylinder) for a in (pn.J0, pn.J1, pn.J2, pn.J3, pn.J4, pn.J5)]
        self.q_ref_prev: F64 | None = None
        self.gains_used = (self.Kpp.copy(), self.Kpd.copy())

    def reset(self) -> None:
        self.effort_pi.reset()
        self.velocity.reset()
        self.q_ref_prev = None

    def step(
        self, q_rad: F64, p_gauge: F64, q_ref: F64, qd_ref: F64 | None = None, compliant: bool = False
    ) -> F64:
        """Valve voltages for J0..J5 tracking ``q_ref`` (and ``qd_ref``, default its difference).

        ``compliant``: no position feedback, the gravity feedforward alone (hand guiding).
        """
        q = np.asarray(q_rad, dtype=float)
        qd = self.velocity(q)
        if qd_ref is None:
            qd_ref = np.zeros(6) if self.q_ref_prev is None else (q_ref - self.q_ref_prev) / self.dt_s
        self.q_ref_prev = np.array(q_ref, dtype=float)
        Kpp, Kpd = self.Kpp.copy(), self.Kpd.copy()
        if self.variable_yaw_gain:
            inertia = self.inertia.inertia(float(q[1]), float(q[2]))  # eq. (26)
            Kpp[0], Kpd[0] = variable_yaw_gains(inertia, self.omega_n, self.zeta, self.inertia.B_nm_s_per_rad)
        if compliant:
            Kpp, Kpd = np.zeros(6), np.zeros(6)
        self.gains_used = (Kpp, Kpd)
        tau_ref = Kpp * (q_ref - q) + Kpd * (qd_ref - qd)
        if self.gravity_compensation:
            tau_ref += am.gravity_feedforward(q, self.p.arm, self.with_instrument)  # eq. (18)-(19)
        if self.friction_compensation and not compliant:
            # the compensation seed 002 4.3 proposes for the lag of q3: Coulomb and viscous
            # friction of the nominal model, on the reference velocity
            sgn = np.where(np.abs(qd_ref) > FRICTION_DEADBAND_RAD_S, np.sign(qd_ref), 0.0)
            tau_ref += self.coulomb * sgn + self.viscous * qd_ref
        effort_ref = tau_ref.copy()
        for i, crank in self._cranks.items():
            effort_ref[i] = tau_ref[i] / am.drive_jacobian(float(q[i]), crank)  # eq. (11)
        drive = self.effort_pi(effort_ref - arm_drive_effort(p_gauge, self.p))
        drive[0] += self.Kb * qd[0]  # eq. (23): compensates the vane's velocity term of eq. (20)
        return to_volts(drive)
