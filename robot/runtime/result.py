"""What every supervisor command returns: ok, or refused with the reason."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Result:
    ok: bool
    reason: str = ""
    """Why the command was refused (empty when ok)."""


OK = Result(True)
