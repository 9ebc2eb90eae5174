"""Where the console keeps its configuration, tokens and audit log: ``PNEUMA_HOME`` (default
``~/.pneuma``)."""

from __future__ import annotations

from pathlib import Path

from pneuma.robot.home import pneuma_home

__all__ = ["audit_path", "pneuma_home", "recordings_dir", "tokens_path"]


def tokens_path(home: Path | None = None) -> Path:
    return (home or pneuma_home()) / "tokens.json"


def audit_path(home: Path | None = None) -> Path:
    return (home or pneuma_home()) / "audit.jsonl"


def recordings_dir(home: Path | None = None) -> Path:
    d = (home or pneuma_home()) / "recordings"
    d.mkdir(parents=True, exist_ok=True)
    return d
