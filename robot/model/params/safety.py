"""The robot process's safety budget: watchdogs, plausibility and limits (all checked before a
setpoint reaches a controller)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneuma.robot.model._param import SEED_GRASPER, param


@dataclass(frozen=True)
class SafetyParams:
    servo_timeout_s: float = param(
        0.050, "a setpoint stream silent this long ends streaming (dVRK watchdog 30 ms, MoveIt Servo 100 ms)"
    )
    sensor_stale_s: float = param(0.020, "no new sensor frame this long is a fault (20 ticks at 1 kHz)")
    pressure_max_gauge_pa: float = param(
        680e3, "a reading above the 600 kPa arm supply by 80 kPa cannot be real: a sensor fault"
    )
    encoder_pot_disagreement_rad: float = param(
        math.radians(3.0), "encoder and potentiometer of a joint further apart than this: a fault"
    )
    tracking_error_rad: float = param(math.radians(20.0), "a joint this far from its setpoint ...")
    tracking_error_time_s: float = param(0.3, "... for this long is a fault (a blocked or failed drive)")
    joint_limit_margin_rad: float = param(math.radians(1.0), "setpoints stay this far inside the limits")
    grasp_torque_max_nm: float = param(0.080, f"{SEED_GRASPER} 4: the grasper's 80 mN m maximum")
    still_band_rad: float = param(
        0.004,
        "registering the RCM needs every arm joint to stay within this band (the tool still; "
        "10 encoder counts) ...",
    )
    still_time_s: float = param(0.2, "... over this long")
    pivot_rate_rad_s: float = param(0.6, "yaw, pitch and roll setpoints move at most this fast")
    insertion_rate_m_s: float = param(0.05, "the depth setpoint moves at most this fast")
    forceps_rate_rad_s: float = param(
        1.0,
        "forceps joint setpoints move at most this fast (seed 000 tracks 60 deg at 0.5 Hz: 3.3 rad/s peak)",
    )
