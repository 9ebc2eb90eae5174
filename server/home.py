"""Where the console keeps its configuration, tokens and audit log: ``PNEUMA_HOME`` (default
``~/.pneuma``)."""

from __future__ import annotations

import os
from pathlib import Path


def pneuma_home() -> Path:
    raw = os.environ.get("PNEUMA_HOME")
    home = Path(raw).expanduser() if raw else Path.home() / ".pneuma"
    home.mkdir(parents=True, exist_ok=True, mode=0o700)
    return home


def tokens_path(home: Path | None = None) -> Path:
    return (home or pneuma_home()) / "tokens.json"


def audit_path(home: Path | None = None) -> Path:
    return (home or pneuma_home()) / "audit.jsonl"


def recordings_dir(home: Path | None = None) -> Path:
    d = (home or pneuma_home()) / "recordings"
    d.mkdir(parents=True, exist_ok=True)
    return d
