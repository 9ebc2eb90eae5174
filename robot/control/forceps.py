"""Wrist forceps control and sensorless force estimation (seed 000 section 3.3-3.4, Fig. 5-6).

Cascade per mechanical joint phi: position PD (Table 2) plus friction compensation by the eq. (4)
model (Table 1) gives the joint torque reference; eq. (3) turns it into the cylinder force
reference; the pneumatic force PI of Fig. 6 (Table 2) gives the valve voltage. The external force
observer (eq. (5)-(9)) runs beside it on the same measurements.

The chambers integrate the valve voltage into cylinder force (:func:`chamber_force_rate`), so the
force PI follows a step of its reference with a lag of 1 / (K_ap x that rate), about 80 ms here. The
Coulomb compensation steps by 2 D e^(2 mu |q1|) at every velocity reversal: through that lag alone
the joint would sit stuck for about 100 ms at each reversal while the reference moves away (the
fingers' 3-4 deg peaks of the 4.1 sinusoids). Its change is therefore also fed straight to the
valve, as the voltage that makes the chambers deliver it (the inverse of their integrator), and the
switch itself is spread over ``friction_switch_s`` so that this voltage stays within the valve's range.
The force PI sees the fed-forward push only when the volts have reached the chambers (spool lag
and tube delay), so that it does not drive the same change a second time.

Static friction is beyond eq. (4) (seed 000 5 names it as the first limit of both tracking and the
estimate): a joint stopped at a reversal stays stuck until its drive exceeds the breakaway level,
and the position error must grow until it does. A joint the moving reference has left behind and
that does not follow is pushed by that level instead (``ForcepsFriction.static_ratio_1``,
identified from the reversals of the friction sweep), fed forward like the switch; the push is
withdrawn as soon as the joint follows, and the observer counts it as friction while the joint
stands still.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control.actuation import areas, forceps_cylinder_force, to_volts
from pneuma.robot.control.filters import PI, Differentiator, LowPass
from pneuma.robot.model import forceps as fm
from pneuma.robot.model.params import NOMINAL, RobotParams

F64 = NDArray[np.float64]
PI_LIMIT_V = 4.0
"""Anti-windup bound of the force integrators (of the 5 V valve half-range)."""
REST_S = 0.05
"""A reference still for this long is at rest (a step's plateau), not passing a reversal."""
STUCK_RAD_S = 1.0
"""The breakaway push fades out as the (5 Hz filtered) joint speed rises to this."""
BREAK_BEHIND_RAD = math.radians(0.3)
"""A joint the moving reference has left this far behind, and that is not following, is stuck:
about 3 x the potentiometer noise (1.4 mrad rms), a third of seed 000 4.1's 1 deg resolution."""
BREAK_FOLLOW_RAD_S = 1.0
"""...not following: its speed the reference's way (20 Hz filtered, 0.16 rad/s rms of noise) is
below this, a third of the 4.1 sinusoids' peak speed."""
BREAK_FILTER_HZ = 20.0
"""Filter of the differentiated potentiometers that watches for a stuck joint."""
BREAK_MOVING_S = 0.01
"""The reference must have moved one way this long before a joint counts as left behind."""
BREAK_MAX_S = 0.15
"""The longest breakaway push; a joint that has not followed by then (held in contact) is not
pushed again until it follows or the reference turns. A reversal's joint breaks free in 20-40 ms."""
MAX_STATIC_RATIO = 2.0
"""The most breakaway over Coulomb friction the controller acts on (seals give 1.1-1.5; a value
above this is a bad calibration, not friction)."""


def chamber_force_rate(params: RobotParams = NOMINAL) -> float:
    """How fast a forceps cylinder's force f = A_a P_a - A_b P_b (seed 000 3.4) grows per valve volt
    about the 5 V centre, N/(s V): the plant the force PI of Fig. 6 closes its loop around.

    With the piston still, each chamber's pressure follows dP/dt = n R T m_dot / V (seed 001
    eq. (6)-(7), polytropic as the plant); the valve feeds one chamber from the supply and vents the
    other, each an ISO 6358 flow through the valve's conductance opened 1 / span per volt. Taken
    at mid stroke with both chambers at mid pressure, where the force loop works at a reversal.
    """
    pn = params.pneumatics
    air, fp = pn.air, pn.forceps
    a_a, a_b = areas(fp.cylinder)
    tube = math.pi * fp.tube.inner_diameter_m**2 / 4.0 * fp.tube.length_m
    v_a = fp.cylinder.dead_volume_m3 + tube + a_a * fp.cylinder.stroke_m / 2.0
    v_b = fp.cylinder.dead_volume_m3 + tube + a_b * fp.cylinder.stroke_m / 2.0
    atm = air.atmosphere_pa
    supply = fp.supply_gauge_pa + atm
    mid = 0.5 * (supply + atm)
    b = pn.valve.critical_ratio_b_1

    def subsonic(ratio: float) -> float:  # ISO 6358: 1 when choked
        return math.sqrt(1.0 - ((ratio - b) / (1.0 - b)) ** 2) if ratio > b else 1.0

    per_volt = fp.valve_conductance_m3_per_s_pa * air.density_anr_kg_per_m3 / pn.valve.span_v
    m_in = per_volt * supply * subsonic(mid / supply)
    m_out = per_volt * mid * subsonic(atm / mid)
    n_r_t = air.polytropic_n_1 * air.gas_constant_j_per_kg_k * air.temperature_k
    return n_r_t * (a_a * m_in / v_a + a_b * m_out / v_b)


@dataclass(frozen=True)
class ForcepsFriction:
    """The eq. (4) friction model the controller and observer use: C, D per mechanical joint
    (N m s/rad, N m) and the capstan mu. Default: seed 000 Table 1; or identified on the robot
    (:func:`pneuma.robot.control.calibration.identify_forceps_friction`)."""

    C_nm_s_per_rad: tuple[float, float, float]
    D_nm: tuple[float, float, float]
    mu_1: float
    static_ratio_1: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Breakaway over Coulomb friction per joint (beyond eq. (4), which has none): 1 is eq. (4)
    alone, no breakaway push. Identified on the instrument, never guessed."""

    @staticmethod
    def table1(params: RobotParams = NOMINAL) -> ForcepsFriction:
        """Table 1's C, D and mu; Table 1 has no static friction, so no breakaway push."""
        f = params.forceps
        return ForcepsFriction(
            (f.C1_nm_s_per_rad, f.Cg_nm_s_per_rad, f.Cg_nm_s_per_rad), (f.D1_nm, f.Dg_nm, f.Dg_nm), f.mu_1
        )

    def coulomb(self, direction: F64, q1_rad: float) -> F64:
        """The Coulomb part of eq. (4) for a direction in [-1, 1] per joint."""
        return fm.coulomb_model(direction, q1_rad, np.asarray(self.D_nm), self.mu_1)

    def torque(self, phi_dot: F64, q1_rad: float, deadband_rad_s: float) -> F64:
        """Z of eq. (4) with these parameters."""
        return fm.friction_model(
            phi_dot, q1_rad, np.asarray(self.C_nm_s_per_rad), np.asarray(self.D_nm), self.mu_1, deadband_rad_s
        )


@dataclass(frozen=True)
class ForcepsEstimate:
    """Observer output: external torques about q (eq. (7)), tip force (eq. (8)), grasp force (eq. (9))."""

    tau_q_ext_nm: F64
    tip: fm.TipForce
    grasp_force_n: float


class ForcepsController:
    """Joint-angle controller with the external force observer (seed 000 Fig. 5)."""

    def __init__(
        self,
        params: RobotParams = NOMINAL,
        dt_s: float = 1e-3,
        friction_compensation: bool = True,
        friction: ForcepsFriction | None = None,
    ) -> None:
        self.p = params
        self.friction = ForcepsFriction.table1(params) if friction is None else friction
        g = params.gains.forceps
        self.dt_s = dt_s
        self.Jx = np.diag(fm.J_x(params.forceps))  # 1/r per joint, eq. (2)
        self.Kpp = np.asarray(g.Kpp_nm_per_rad)
        self.Kpd = np.asarray(g.Kpd_nm_s_per_rad)
        self.force_pi = PI(g.Kap_v_per_n, g.Kai_v_per_n_s, dt_s, 3, PI_LIMIT_V)
        self.velocity = Differentiator(g.velocity_filter_hz, dt_s, 3)
        self.observer_velocity = Differentiator(g.observer_velocity_filter_hz, dt_s, 3)
        self.observer_lp = LowPass(g.observer_filter_hz, dt_s, 3)
        self.friction_compensation = friction_compensation
        self.deadband = g.friction_deadband_rad_s
        self.error_band = g.friction_error_band_rad
        self.error_dead = g.friction_error_deadzone_rad
        self.switch_s = g.friction_switch_s
        self.force_rate_n_per_s_v = chamber_force_rate(params)
        self._still_s = np.zeros(3)
        self.coulomb_direction = np.zeros(3)
        """The reference's sgn in eq. (4), as switched (over ``friction_switch_s``) at reversals."""
        self.feedforward_v = np.zeros(3)
        """The valve voltage that delivers this tick's change of the Coulomb compensation."""
        self.breakaway = np.zeros(3)
        """The push beyond the Coulomb level, in its units, while a joint is stuck (static friction)."""
        self.break_velocity = Differentiator(BREAK_FILTER_HZ, dt_s, 3)
        fp = params.pneumatics
        # volts reach the chambers' force through the spool's lag and the tube's transport delay
        self._ff_delay = round(
            (fp.forceps.tube.delay_s + 1.0 / (2 * math.pi * fp.valve.spool_natural_hz)) / dt_s
        )
        self._ff_line: deque[F64] = deque(np.zeros(3) for _ in range(self._ff_delay))
        self._excess = (
            np.clip(np.asarray(self.friction.static_ratio_1, dtype=float), 1.0, MAX_STATIC_RATIO) - 1.0
        )
        """The breakaway push's level over the Coulomb level, per joint (bounded, whatever a file says)."""
        self._break_way = np.zeros(3)
        self._way_s = np.zeros(3)
        self._stuck_s = np.zeros(3)
        self._spent = np.zeros(3, dtype=bool)
        self.phi_ref_prev: F64 | None = None
        self.estimate = ForcepsEstimate(np.zeros(3), fm.tip_force(np.zeros(2), np.zeros(2)), 0.0)

    def reset(self) -> None:
        self.force_pi.reset()
        self.velocity.reset()
        self.observer_velocity.reset()
        self.observer_lp.reset()
        self.phi_ref_prev = None
        self._still_s[:] = 0.0
        self.coulomb_direction = np.zeros(3)
        self.feedforward_v = np.zeros(3)
        self.breakaway = np.zeros(3)
        self.break_velocity.reset()
        self._ff_line = deque(np.zeros(3) for _ in range(self._ff_delay))
        self._break_way = np.zeros(3)
        self._way_s = np.zeros(3)
        self._stuck_s = np.zeros(3)
        self._spent = np.zeros(3, dtype=bool)

    def measured_torque(self, p_gauge: F64) -> F64:
        """Driving torques tau_phi of the mechanical joints from the pressures, eq. (3)."""
        return fm.tau_phi_from_cylinder_force(forceps_cylinder_force(p_gauge, self.p), self.p.forceps)

    def measured_phi(self, pot_m: F64) -> F64:
        return np.asarray(pot_m) * self.Jx  # eq. (2)

    def step(self, pot_m: F64, p_gauge: F64, q_ref: F64) -> F64:
        """Valve voltages (3) for motion-angle references ``q_ref`` (q1, q2, q3), rad."""
        phi = self.measured_phi(pot_m)
        q = fm.q_from_phi(phi)
        phi_dot = self.velocity(phi)
        phi_dot_slow = self.observer_velocity(phi)
        phi_ref = fm.phi_from_q(q_ref)
        phi_ref_dot = np.zeros(3) if self.phi_ref_prev is None else (phi_ref - self.phi_ref_prev) / self.dt_s
        self.phi_ref_prev = phi_ref
        tau_ref = self.Kpp * (phi_ref - phi) + self.Kpd * (phi_ref_dot - phi_dot)
        hold = np.zeros(3)
        feedforward = np.zeros(3)
        if self.friction_compensation:
            # eq. (4) on the reference velocity; with the reference at rest, the direction the
            # error asks for, so that a small step breaks the joint free (1 deg steps, seed 000 4.1)
            moving = np.abs(phi_ref_dot) > self.deadband
            self._still_s = np.where(moving, 0.0, self._still_s + self.dt_s)
            # a step's plateau (not the reversal of a sinusoid), with the joint stuck: a push to
            # break it free, withdrawn as soon as it moves so that it does not hunt
            at_rest = self._still_s > REST_S
            e = phi_ref - phi
            error_dir = np.sign(e) * np.clip(
                (np.abs(e) - self.error_dead) / (self.error_band - self.error_dead), 0, 1
            )
            error_dir *= np.clip(1.0 - np.abs(phi_dot_slow) / STUCK_RAD_S, 0.0, 1.0)  # withdrawn once moving
            # sgn(phi_ref') of eq. (4), switched at a reversal at the rate the valve can deliver
            ramp = 2.0 * self.dt_s / self.switch_s
            target = np.where(moving, np.sign(phi_ref_dot), 0.0)
            ref_dir = self.coulomb_direction + np.clip(target - self.coulomb_direction, -ramp, ramp)
            q1 = float(q[0])
            level = self.friction.coulomb(np.ones(3), q1)  # eq. (4)'s D e^(2 mu |q1|) per joint
            # static friction (beyond eq. (4)): a joint the moving reference has left behind, and
            # that does not follow, is stuck; it is pushed by the breakaway level, static_ratio x
            # the Coulomb level, withdrawn as soon as it follows (seed 000 5 names static friction
            # as what limits both tracking and the estimate)
            follow = self.break_velocity(phi) * target
            # the reference must have gone one way for BREAK_MOVING_S (not a tremor of the setpoint)
            same_way = (target != 0.0) & (target == self._break_way)
            self._way_s = np.where(same_way, self._way_s + self.dt_s, 0.0)
            self._break_way = target
            following = follow >= BREAK_FOLLOW_RAD_S
            behind = (phi_ref - phi) * target > BREAK_BEHIND_RAD
            stuck = (self._way_s >= BREAK_MOVING_S) & behind & ~following
            # one spell of at most BREAK_MAX_S until the joint follows or the reference turns: a jaw
            # held in contact is not pushed on and on
            self._stuck_s = np.where(stuck, self._stuck_s + self.dt_s, 0.0)
            spent = self._spent | (self._stuck_s > BREAK_MAX_S)
            self._spent = np.where(following | ~same_way, False, spent)
            stuck &= ~self._spent
            brk_target = np.where(stuck, self._excess * target, 0.0)
            brk = self.breakaway + np.clip(brk_target - self.breakaway, -ramp, ramp)
            # both changes' force, made by the chambers' inverse: volts = force rate / rate per volt
            change_nm = level * (ref_dir + brk - self.coulomb_direction - self.breakaway)
            change_n = fm.cylinder_force_from_tau_phi(change_nm, self.p.forceps)  # eq. (3) inverted
            feedforward = change_n / (self.dt_s * self.force_rate_n_per_s_v)
            self.coulomb_direction = ref_dir
            self.breakaway = brk
            # the fed-forward push reaches the force PI's reference when the valve's volts reach
            # the chambers (spool and tube), so that the PI does not push it a second time
            self._ff_line.append(level * (ref_dir + brk))
            fed = self._ff_line.popleft()
            at_rest_push = level * error_dir
            tau_ref += np.asarray(self.friction.C_nm_s_per_rad) * phi_ref_dot + np.where(
                at_rest, at_rest_push, fed
            )
            # what static friction takes while the joint stands still: the at-rest push, or the
            # breakaway part of the push at a stuck reversal (the observer counts it as friction)
            hold = np.where(at_rest, at_rest_push, level * brk)
        self.feedforward_v = feedforward
        f_ref = fm.cylinder_force_from_tau_phi(tau_ref, self.p.forceps)  # eq. (3) inverted
        f = forceps_cylinder_force(p_gauge, self.p)
        self._observe(phi, phi_dot_slow, q, f, hold)
        return to_volts(self.force_pi(f_ref - f) + feedforward)

    def _observe(self, phi: F64, phi_dot: F64, q: F64, f_cyl: F64, hold: F64) -> None:
        """External force observer, eq. (5)-(9): tau_phi_ext = tau_phi - Z.

        A joint held still against its static friction is pushed by the compensation ``hold`` (at
        rest, or the breakaway push at a stuck reversal); while it does not move, that push is what
        its friction takes, so Z counts it.
        """
        tau_phi = fm.tau_phi_from_cylinder_force(f_cyl, self.p.forceps)  # eq. (3)
        z = self.friction.torque(phi_dot, float(q[0]), self.deadband)  # eq. (4)
        still = np.abs(phi_dot) <= self.deadband
        z = np.where(still, z + hold, z)
        tau_phi_ext = self.observer_lp(tau_phi - z)  # eq. (5)
        tau_q_ext = fm.tau_q_from_tau_phi(tau_phi_ext)  # eq. (6)-(7)
        self.estimate = ForcepsEstimate(
            tau_q_ext_nm=tau_q_ext,
            tip=fm.tip_force(q, tau_q_ext[:2], self.p.forceps),  # eq. (8)
            grasp_force_n=fm.grasp_force(float(tau_q_ext[2]), self.p.forceps),  # eq. (9)
        )
