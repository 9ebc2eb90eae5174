"""The shipped demo sessions (``sessions/*.toml`` beside this module) and how a session is named:
a shipped session's name, or a session file."""

from __future__ import annotations

from pathlib import Path

from pneuma.robot.errors import ParameterError

SESSIONS_DIR = Path(__file__).resolve().parent / "sessions"


def shipped() -> dict[str, Path]:
    """Every shipped session by name (its file's stem)."""
    return {f.stem: f for f in sorted(SESSIONS_DIR.glob("*.toml"))}


def resolve(name: str) -> Path:
    """The file of a session named on the command line: a ``.toml`` path as given, else a shipped one."""
    if name.endswith(".toml"):
        return Path(name)
    found = shipped().get(name)
    if found is None:
        raise ParameterError(f"no session {name!r}; shipped: {', '.join(shipped())} (or give a .toml file)")
    return found
