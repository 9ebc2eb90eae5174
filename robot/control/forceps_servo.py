"""The wrist forceps' joint setpoint around its controller (seed 000 section 3.3-3.4).

The setpoint is kept in the mechanical joints phi of eq. (2) and given in the motion angles
q = (q1, q2, q3) of eq. (1): a goal (``move_to``) is approached at ``forceps_rate_rad_s``; a streamed
setpoint (``servo``, seed 000 4.1's sinusoids and staircases) reaches the controller as it is.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pneuma.robot.control.config import ControllerConfig
from pneuma.robot.control.forceps import ForcepsController, ForcepsEstimate, ForcepsFriction
from pneuma.robot.control.limits import Checked, as_setpoint, clamp_joints, jump_refusal
from pneuma.robot.model import forceps as fm
from pneuma.robot.model.params import NOMINAL, RobotParams

F64 = NDArray[np.float64]
FORCEPS_JOINTS = ("q1", "q2", "q3")


class Forceps:
    """The forceps' setpoint (``phi_cmd``), its rate-limited goal and :class:`ForcepsController`."""

    def __init__(
        self,
        params: RobotParams = NOMINAL,
        dt_s: float = 1e-3,
        config: ControllerConfig | None = None,
        friction: ForcepsFriction | None = None,
    ) -> None:
        cfg = ControllerConfig() if config is None else config
        self.p = params
        self.controller = ForcepsController(
            params, dt_s, friction_compensation=cfg.forceps_friction_compensation, friction=friction
        )
        fp, s = params.forceps, params.safety
        self.q_lo = np.asarray(fp.q_min_rad, dtype=float) - np.array([0.0, 0.0, s.forceps_squeeze_rad])
        """Lowest setpoint (q1, q2, q3), rad: the joint range, the opening allowed past closed by
        ``forceps_squeeze_rad`` so that the jaws can squeeze."""
        self.q_hi = np.asarray(fp.q_max_rad, dtype=float)
        self.step_rad = s.forceps_rate_rad_s * dt_s
        self.jump_max_rad = s.forceps_servo_jump_max_rad
        self.phi_cmd = np.zeros(3)
        self.goal: F64 | None = None
        """A goal in phi approached at the rate limit, or None."""
        self.phi = np.zeros(3)
        """The latest measured phi, rad."""

    @property
    def estimate(self) -> ForcepsEstimate:
        """The external force observer's output (seed 000 eq. (5)-(9))."""
        return self.controller.estimate

    @property
    def phi_cmd(self) -> F64:
        """This tick's setpoint in the mechanical joints phi, rad."""
        return self._phi_cmd

    @phi_cmd.setter
    def phi_cmd(self, phi: F64) -> None:
        self._phi_cmd = phi
        self._q_cmd = fm.q_from_phi(phi)  # once per change, not every tick

    @property
    def q_cmd(self) -> F64:
        """The setpoint in (q1, q2, q3), rad (a copy)."""
        return self._q_cmd.copy()

    @property
    def q(self) -> F64:
        """The measured (q1, q2, q3), rad."""
        return fm.q_from_phi(self.phi)

    def measure(self, pot_m: F64) -> None:
        self.phi = self.controller.measured_phi(pot_m)

    def reset(self) -> None:
        """Setpoint where the forceps is, no goal; the controller restarts."""
        self.phi_cmd = self.phi.copy()
        self.goal = None
        self.controller.reset()

    def freeze(self) -> None:
        """Stop where the setpoint is."""
        self.goal = None

    def check(self, q_rad: object) -> Checked:
        """A forceps pose (q1, q2, q3) of eq. (1), rad, as ``move_to`` takes it: refused outside
        the joint range (no clamping: a goal is a place, not a stream)."""
        try:
            q = as_setpoint(q_rad, 3, "a forceps pose (q1, q2, q3) in rad")
        except ValueError as exc:
            return Checked(None, refusal=str(exc))
        fp = self.p.forceps
        d = math.degrees
        bad = [
            f"q{i + 1} {d(v):.1f} deg outside [{d(lo):.1f}, {d(hi):.1f}] deg"
            for i, (v, lo, hi) in enumerate(zip(q, fp.q_min_rad, fp.q_max_rad, strict=True))
            if not lo <= v <= hi
        ]
        if bad:
            return Checked(None, refusal="forceps pose outside its limits: " + "; ".join(bad))
        return Checked(q)

    def move_to(self, q_rad: F64) -> None:
        """Approach the pose ``q_rad`` (checked by :meth:`check`) at ``forceps_rate_rad_s``."""
        self.goal = fm.phi_from_q(np.asarray(q_rad, dtype=float))

    def check_servo(self, q_rad: object, previous: F64) -> Checked:
        """A streamed setpoint (q1, q2, q3), rad: clamped into [q_lo, q_hi], refused if a joint
        moves more than ``forceps_servo_jump_max_rad`` from ``previous``."""
        try:
            q = as_setpoint(q_rad, 3, "a forceps setpoint (q1, q2, q3) in rad")
        except ValueError as exc:
            return Checked(None, refusal=str(exc))
        q, note = clamp_joints(q, self.q_lo, self.q_hi, FORCEPS_JOINTS)
        why = jump_refusal(q, previous, self.jump_max_rad, FORCEPS_JOINTS)
        return Checked(None, note, why) if why else Checked(q, note)

    def servo(self, q_rad: F64) -> None:
        """Follow ``q_rad`` (checked by :meth:`check_servo`) directly from this tick on."""
        self.phi_cmd = fm.phi_from_q(np.asarray(q_rad, dtype=float))
        self.goal = None

    def step(self, pot_m: F64, p_gauge: F64, opening_rad: float | None = None, moving: bool = True) -> F64:
        """Three valve voltages. ``opening_rad``: the jaws' opening q3 from the master handle
        (teleoperation), q1 and q2 held; ``moving``: False holds the goal back (paused, faulted)."""
        if opening_rad is not None:
            q = self.q_cmd
            q[2] = opening_rad
            self.phi_cmd = fm.phi_from_q(q)
        elif moving and self.goal is not None and not np.array_equal(self.goal, self._phi_cmd):
            step = np.minimum(np.maximum(self.goal - self._phi_cmd, -self.step_rad), self.step_rad)
            self.phi_cmd = self._phi_cmd + step
        return self.controller.step(pot_m, p_gauge, self._q_cmd)
