"""The haptic channel's passivity guard on the grasping master (seed 001 eq. (22)'s display).

A time-domain passivity observer and controller at the master's port (Hannaford and Ryu, IEEE T-RA
18(1), 2002). The observer integrates the energy the hand puts into the master, ``E += F_b dx_m``
(the measured bellows force F_b, which opens the handle, times the handle's closing travel), its
credit decaying at ``observer_leak_per_s`` and capped at what the display's force could store over
``observer_credit_travel_m`` of travel. A passive channel (an object rendered as a spring of
beta times its stiffness, plus the bellows' air and friction) keeps it at or above zero; below zero
the channel has given the hand energy it never took in: the limit cycle of seed 001 section 6, which
drives the handle open and lets the jaws go. The controller then takes from the bellows' force
reference, while the handle opens, what removes that energy on this tick (``cut dx = -E``), and
counts it as dissipated. Where that is not enough (the dissipated power, averaged over
``gain_power_window_s``, above ``gain_power_max_w``), the displayed gain is lowered; it comes back
slowly once the channel is quiet. The guard trusts no model of the loop: it acts on what the
sensors show. Parameters: :class:`pneuma.robot.model.params.haptics.HapticGuardParams`.
"""

from __future__ import annotations

from pneuma.robot.model.params import NOMINAL, RobotParams

_MIN_TRAVEL_M = 1e-7
"""Below this travel a tick the handle is still: no energy to take through the force."""


class PassivityGuard:
    """Observer, controller and the displayed gain's share, for one master; ``limit`` every tick."""

    def __init__(self, params: RobotParams = NOMINAL, dt_s: float = 1e-3) -> None:
        h = params.haptics
        self.dt_s = float(dt_s)
        self._leak = h.observer_leak_per_s * self.dt_s
        self._credit_m = h.observer_credit_travel_m
        self._avg = self.dt_s / h.gain_power_window_s
        self._p_max = h.gain_power_max_w
        self._drop = h.gain_drop_per_s * self.dt_s
        self._recover = h.gain_recover_per_s * self.dt_s
        self._floor = h.gain_floor_1
        self.reset()

    def reset(self) -> None:
        self.energy_j = 0.0
        """The observed energy, J (the hand's input less what the channel gave back)."""
        self.dissipated_j = 0.0
        """What the controller has taken out since the guard started, J."""
        self.power_w = 0.0
        """The dissipated power, averaged over ``gain_power_window_s``, W."""
        self.gain_1 = 1.0
        """The share of the haptic gain the handle displays now (1: all of it)."""
        self.lowered = False
        """The share is below 1: the channel generated more than the controller could take out."""
        self._x_prev_m: float | None = None
        self._notice = ""

    def limit(self, F_ref_n: float, F_n: float, x_m_m: float) -> float:
        """This tick's bellows force reference: ``F_ref_n`` less what removes the energy the
        channel generated (never below 0), from the measured bellows force ``F_n`` (N, opening the
        handle) and the handle's travel ``x_m_m`` (m, closing positive). Call it once a tick, the
        reference built on :attr:`gain_1` of the gain."""
        dx = 0.0 if self._x_prev_m is None else x_m_m - self._x_prev_m
        self._x_prev_m = x_m_m
        e = self.energy_j + F_n * dx
        if e > 0.0:
            e = min(e - self._leak * e, F_ref_n * self._credit_m)
        cut = 0.0
        if e < 0.0 and dx < -_MIN_TRAVEL_M and F_ref_n > 0.0:
            cut = min(F_ref_n, -e / -dx)
            e += cut * -dx
            self.dissipated_j += cut * -dx
        self.energy_j = e
        self.power_w += (cut * -dx / self.dt_s - self.power_w) * self._avg
        self._gain(self.power_w)
        return F_ref_n - cut

    def _gain(self, power_w: float) -> None:
        if power_w > self._p_max:
            if not self.lowered:
                self._notice = (
                    f"the haptic channel generated energy (the passivity controller dissipates "
                    f"{1e3 * power_w:.1f} mW, the bound is {1e3 * self._p_max:.0f} mW): the displayed "
                    "gain is lowered until it is quiet"
                )
            self.lowered = True
            self.gain_1 = max(self._floor, self.gain_1 - self._drop * self.gain_1)
        elif power_w < 0.5 * self._p_max and self.gain_1 < 1.0:
            self.gain_1 = min(1.0, self.gain_1 + self._recover)
            self.lowered = self.gain_1 < 1.0

    def take_notice(self) -> str:
        """What to report once as the gain is first lowered (then empty until it is again)."""
        out, self._notice = self._notice, ""
        return out
