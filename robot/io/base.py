"""The IO interface the runtime drives, and the controls that exist only in simulation.

A backend advances one tick when it is written: it applies the valve voltages and returns the sensor
frame of the tick, so that with simulated IO the plant and the controllers advance in lockstep.
The runtime asks ``isinstance(io, SimControls)`` before using a simulation-only control.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from pneuma.robot.io.signals import F64, GroundTruth, SensorFrame


class RobotIO(Protocol):
    """One IO backend: the in-process plant (``sim``) or an IO board (``device``)."""

    kind: str

    def exchange(self, volts: F64, vent: bool) -> SensorFrame | None:
        """Send one tick's valve command (``N_VALVES`` volts) and the dump valve (``vent``), and
        return the newest sensor frame (None if none has arrived)."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class SimControls(Protocol):
    """What exists only in simulation: the plant's truth and its environment. On hardware the jigs
    are real objects, the trocar is a real wall and the grip is the operator's own hand."""

    def truth(self) -> GroundTruth:
        """The plant's true state, for evaluation and display only."""
        ...

    def set_jig(self, jig: str) -> None:
        """Place a force-sensor jig: ``z``, ``y``, ``grasp`` or ``none``."""
        ...

    def set_trocar(self, p_base_rcm_m: F64 | None) -> None:
        """Put an abdominal wall's trocar at the RCM (base frame, m), or remove it (None)."""
        ...

    def set_hand_guide_force(self, force_base_n: F64) -> None:
        """A hand pushing the tool tip (N, base frame); zero lets go."""
        ...

    def set_grip(self, closure: float) -> None:
        """The operator's grip on the master handle, 0 (released) to 1 (closed)."""
        ...
