"""``PNEUMA_HOME`` (default ``~/.pneuma``): where Pneuma keeps what it must remember between runs,
readable by its user alone (the console's tokens and audit log, the robots' commander credentials)."""

from __future__ import annotations

import os
from pathlib import Path


def pneuma_home() -> Path:
    raw = os.environ.get("PNEUMA_HOME")
    home = Path(raw).expanduser() if raw else Path.home() / ".pneuma"
    home.mkdir(parents=True, exist_ok=True, mode=0o700)
    return home
