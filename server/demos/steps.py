"""A scripted session: a short TOML file of steps, validated before anything moves.

    name = "pivot-tour"
    summary = "..."
    instrument = "wrist-forceps"        # what the session needs (its own robot is started with it)

    [[step]]
    do = "enable"

    [[step]]
    do = "pivot_sinusoid"
    axis = "yaw"
    amplitude_deg = 15
    freq_hz = 0.2
    cycles = 2

Every step is one of the models below (``do`` names it); an unknown step, a missing or extra field,
or a value out of range is refused with the step's number and what would be valid.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Literal

from pneuma.robot.errors import ParameterError
from pneuma.server.demos.expr import compile_expr
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator


class _Step(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    note: str = ""
    """Printed as the step runs (what the audience should watch)."""


class Simple(_Step):
    do: Literal["take_control", "release_control", "enable", "disable", "estop", "register_rcm"]


class Home(_Step):
    do: Literal["home"]
    timeout_s: float = Field(30.0, gt=0, le=120)


class Mode(_Step):
    do: Literal["mode"]
    mode: Literal["hold", "hand-guide", "pivot", "teleop"]


class Wait(_Step):
    do: Literal["wait"]
    seconds: float = Field(gt=0, le=600)


Point = Annotated[list[float], Field(min_length=3, max_length=3)]


class HandGuideTo(_Step):
    do: Literal["hand_guide_to"]
    point_m: Point | Literal["default_rcm"] = "default_rcm"
    """Where the tool tip is guided (base frame), or the robot's default trocar point."""
    tolerance_m: float = Field(0.002, gt=0, le=0.05)
    timeout_s: float = Field(30.0, gt=0, le=120)


class PivotTo(_Step):
    do: Literal["pivot_to"]
    yaw_deg: float = Field(ge=-90, le=90)
    pitch_deg: float = Field(ge=-90, le=90)
    depth_mm: float = Field(ge=0, le=500)
    roll_deg: float = Field(0.0, ge=-180, le=180)
    duration_s: float = Field(2.0, gt=0, le=60)


class PivotSinusoid(_Step):
    do: Literal["pivot_sinusoid"]
    axis: Literal["yaw", "pitch"]
    amplitude_deg: float = Field(gt=0, le=45)
    freq_hz: float = Field(gt=0, le=2)
    cycles: float = Field(gt=0, le=50)
    max_error_deg: float | None = Field(None, gt=0)
    """Fail the step if the pivot tracking error ever exceeds this."""


class ForcepsTo(_Step):
    do: Literal["forceps_to"]
    q_deg: list[float] = Field(min_length=3, max_length=3)
    settle_s: float = Field(1.0, ge=0, le=30)


class Jig(_Step):
    do: Literal["jig"]
    jig: Literal["none", "z", "y", "grasp"]


class Grip(_Step):
    do: Literal["grip"]
    closure: float = Field(ge=0, le=1)
    settle_s: float = Field(1.0, ge=0, le=30)


class HapticGain(_Step):
    do: Literal["haptic_gain"]
    beta: float | None = Field(None, ge=0)
    times_limit: float | None = Field(None, ge=0)
    """The gain as a multiple of the robot's stability limit (instead of ``beta``)."""
    expect: Literal["ok", "refused"] = "ok"

    @model_validator(mode="after")
    def _one_gain(self) -> HapticGain:
        if (self.beta is None) == (self.times_limit is None):
            raise ValueError("give either beta or times_limit (the gain as a multiple of the limit)")
        return self


class Assert(_Step):
    do: Literal["assert"]
    that: str
    """An expression over the robot's state (see ``demos/expr.py``), e.g. ``rcm_error_mm < 3``."""
    within_s: float = Field(0.0, ge=0, le=120)
    """Wait up to this long for it to hold."""

    @field_validator("that")
    @classmethod
    def _compiles(cls, that: str) -> str:
        try:
            compile_expr(that)
        except ParameterError as exc:
            raise ValueError(str(exc)) from None
        return that


class Record(_Step):
    do: Literal["record"]
    action: Literal["start", "stop"]


Step = Annotated[
    Simple | Home | Mode | Wait | HandGuideTo | PivotTo | PivotSinusoid | ForcepsTo | Jig | Grip | HapticGain
    | Assert | Record,
    Field(discriminator="do"),
]  # fmt: skip
STEP_MODELS: tuple[type[_Step], ...] = (Simple, Home, Mode, Wait, HandGuideTo, PivotTo, PivotSinusoid)
STEP_MODELS += (ForcepsTo, Jig, Grip, HapticGain, Assert, Record)
STEP_NAMES = sorted(
    {name for model in STEP_MODELS for name in model.model_fields["do"].annotation.__args__}  # type: ignore[union-attr]
)


class Session(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str
    summary: str
    instrument: Literal["wrist-forceps", "grasper"] = "wrist-forceps"
    step: list[Step] = Field(min_length=1)


def load_session(path: Path) -> Session:
    """Parse and validate a session file; ParameterError saying where and what is wrong."""
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"{path}: no such session file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not TOML: {exc}") from None
    try:
        return Session.model_validate(raw)
    except ValidationError as exc:
        parts = []
        for err in exc.errors():
            loc = list(err["loc"])
            where = ".".join(str(x) for x in loc)
            if len(loc) >= 2 and loc[0] == "step" and isinstance(loc[1], int):
                where = f"step {loc[1] + 1}" + (
                    "." + ".".join(str(x) for x in loc[3:]) if len(loc) > 3 else ""
                )
            msg = err["msg"]
            if err["type"] == "union_tag_invalid":
                msg = f"unknown step; steps: {', '.join(STEP_NAMES)}"
            elif err["type"] == "union_tag_not_found":
                msg = f"the step has no do (what to do); steps: {', '.join(STEP_NAMES)}"
            elif err["type"] == "value_error":
                msg = msg.removeprefix("Value error, ")
            parts.append(f"{where}: {msg}")
        raise ParameterError(f"{path}: " + "; ".join(parts)) from None
