"""``pneuma replay``'s keys and messages: a recording played on Zenoh as the robot."""

from __future__ import annotations

from typing import Literal

from pneuma.robot.protocol.messages import Finite, Message
from pydantic import Field, model_validator

REPLAY_CONTROL = "replay/control"
REPLAY_STATUS = "replay/status"


class ReplayControl(Message):
    """``replay/control`` (a query to ``pneuma replay``): pause, play or seek; an empty query (action
    ``status``) only asks for the status. Replied with :class:`ReplayStatus`, or an error Reply."""

    action: Literal["pause", "play", "seek", "status"] = "status"
    t_s: Finite | None = Field(default=None, ge=0.0, description="Seek target, s from the recording's start.")
    speed: Finite | None = Field(default=None, ge=0.01, le=100.0, description="New playback speed.")

    @model_validator(mode="after")
    def _seek_has_target(self) -> ReplayControl:
        if self.action == "seek" and self.t_s is None:
            raise ValueError("seek needs t_s (s from the recording's start)")
        return self


class ReplayStatus(Message):
    """Where a replay is: replied to ``replay/control`` and published on ``replay/status``."""

    t_s: Finite
    """Playhead, s from the recording's start."""
    duration_s: Finite
    paused: bool
    speed: Finite
    file: str
    at_end: bool = False
    """Stopped at the last frame (without ``--loop``); play starts again from the beginning."""
    loop: bool = False
