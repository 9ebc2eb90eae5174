"""What an experiment is: named parameters with ranges, metrics, and the paper's figures."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pneuma.robot.errors import ParameterError


@dataclass(frozen=True)
class Param:
    """One settable parameter: default, valid range, unit and meaning."""

    default: float
    lo: float
    hi: float
    unit: str
    help: str
    integer: bool = False

    def describe(self, name: str) -> str:
        return f"{name} in [{self.lo:g}, {self.hi:g}] {self.unit} (default {self.default:g}): {self.help}"


Progress = Callable[[float], None]
"""Called with the fraction done, 0..1."""


@dataclass(frozen=True)
class Outcome:
    """Metrics of one run, and the time series behind them (for plots and reports)."""

    metrics: dict[str, Any]
    series: dict[str, Any] = field(default_factory=dict)
    table: tuple[dict[str, Any], ...] = ()
    """Rows printed under the metrics, one dict each with the same keys (haptic-stability's envelope)."""


@dataclass(frozen=True)
class Experiment:
    name: str
    seed_ref: str
    summary: str
    params: Mapping[str, Param]
    paper: Mapping[str, Any]
    """The paper's reported figure for each metric it reports (absent: the paper gives none)."""
    run: Callable[[dict[str, float], Progress], Outcome]
    fast: Mapping[str, float] = field(default_factory=dict)
    """Reduced settings for the test suite (shorter durations); still the same experiment."""

    def resolve(self, sets: Mapping[str, str]) -> dict[str, float]:
        """Defaults overridden by ``--set KEY=VALUE`` strings; unknown keys and out-of-range or
        malformed values are refused with the list of valid keys and ranges."""
        valid = "; ".join(p.describe(k) for k, p in self.params.items()) or "(none)"
        out = {k: p.default for k, p in self.params.items()}
        for key, text in sets.items():
            if key not in self.params:
                raise ParameterError(f"unknown parameter {key!r} for {self.name}; valid: {valid}")
            p = self.params[key]
            try:
                value = float(text)
            except ValueError:
                raise ParameterError(f"{key}={text!r} is not a number; {p.describe(key)}") from None
            if not math.isfinite(value) or not (p.lo <= value <= p.hi):
                raise ParameterError(f"{key}={text} out of range; {p.describe(key)}")
            if p.integer and value != int(value):
                raise ParameterError(f"{key}={text} must be an integer; {p.describe(key)}")
            out[key] = value
        return out


def parse_sets(items: list[str]) -> dict[str, str]:
    """``["a=1", "b=2"]`` -> ``{"a": "1", "b": "2"}``; a malformed item is refused."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--set takes KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out
