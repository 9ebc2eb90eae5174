"""Parameters of the haptic channel's passivity guard (the grasping master of seed 001): a
time-domain passivity observer and controller on the master's port (Hannaford and Ryu, "Time-domain
passivity control of haptic interfaces", IEEE T-RA 18(1), 2002), and the displayed gain it lowers
when that is not enough. Seed 001 gives none of these: each value says why it was chosen."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneuma.robot.model._param import SEED_GRASPER, param


@dataclass(frozen=True)
class HapticGuardParams:
    observer_leak_per_s: float = param(
        1.0,
        "the observed energy's credit decays at 1/s: energy the hand put in and the bellows' air "
        "or friction spent seconds ago no longer pays for what the channel gives out now. Ryu's "
        "observer as published (no decay) lets a long squeeze bank enough to hide seed 001 7.3's "
        "2 Hz limit cycle (torque ripple 3.2 mN m, 0.36 s of lost contact at beta 12); at 3/s a "
        "rendered spring's own return is taken for generated energy (a third of it cut at 1 Hz)",
    )
    observer_credit_travel_m: float = param(
        1.0e-3,
        "... and the credit is capped at the display's force times 1 mm of handle travel: what "
        "the rendered object could store and give back (the handle moves 0.3-1 mm on the jig at "
        "beta 12). With the decay: ripple 0.55-0.75 mN m and no lost contact over draws 0-4 at "
        "beta 12 (8.8 mN m and 1.8 s without the guard)",
    )
    gain_power_max_w: float = param(
        5.0e-3,
        "the controller dissipating more than 5 mW (averaged over gain_power_window_s) lowers the "
        "displayed gain: holding the jig below the robot's beta limit (12, 16) it dissipates "
        "0.1-2.6 mW a second, at 1.5 and 2 times the limit 13-20 mW in the first second, which it "
        "cannot remove alone (ripple 6 mN m with the gain kept)",
    )
    gain_power_window_s: float = param(
        1.0, "the dissipated power's averaging time: two cycles of the 2 Hz loop"
    )
    gain_drop_per_s: float = param(
        2.0, "while over the bound the displayed gain's share falls at 2/s (halved in 0.35 s)"
    )
    gain_recover_per_s: float = param(
        0.05,
        "below half the bound it comes back at 0.05/s (20 s from the floor to the full gain): slowly, "
        "so that the gain that oscillated is not restored within the operator's grasp",
    )
    gain_floor_1: float = param(
        0.2,
        f"the share never falls below 0.2: the handle still shows the grasp (seed 001 7.3: the "
        f"surgeon needs the torque at some gain, {SEED_GRASPER} 4)",
    )


@dataclass(frozen=True)
class HapticEnvelope:
    """The conditions over which the robot's haptic gain limit must hold: the bilateral loop
    (robot/control/stability.py) is linearised at every corner of this box and at Table 3's
    point, and the robot accepts at most the least of those limits over ``margin_1``
    (robot/control/haptic_envelope.py). Seed 001 gives one point (Table 3); the ranges say why."""

    object_stiffness_nm_per_m: tuple[float, float] = param(
        (25.0, 200.0),
        f"from a soft organ (25, below Table 3's 60.2 for the organ the seed grasps) to the "
        f"six-axis sensor's jig (200, {SEED_GRASPER} 7.3), the stiffest thing the jaws hold",
    )
    opening_rad: tuple[float, float] = param(
        (math.radians(10.0), math.radians(50.0)),
        f"the grasp openings of {SEED_GRASPER} 7.2 (Fig. 14: 10-50 deg)",
    )
    hand_mass_kg: tuple[float, float] = param(
        (8.75, 26.25), "Table 3's m_h = 17.5 kg (reflected to the handle's travel) from half to 1.5 times"
    )
    hand_damping_n_s_per_m: tuple[float, float] = param(
        (50.0, 350.0),
        "Table 3's c_h = 175 N s/m from a relaxed grip (50) to twice it: a hand's damping grows "
        "several-fold with its grip force",
    )
    hand_stiffness_n_per_m: tuple[float, float] = param(
        (50.0, 350.0), "Table 3's k_h = 175 N/m over the same range as its damping"
    )
    margin_1: float = param(
        1.5,
        "the limit the robot enforces is the envelope's least over 1.5 (a gain margin of 3.5 dB): "
        "the linear model leaves out the valves' and seals' nonlinearity and the mismatch of each "
        "instrument (10 % per parameter)",
    )
