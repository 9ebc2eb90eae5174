"""Identification runs kept between experiments: a result computed once per instrument and per
version of the code that computes it.

A friction identification is a deterministic lockstep run (the same mismatch draw and sensor noise
give the same result to the last bit), so its result is stored under the cache directory with a key
made of what it was computed on (the draw) and a fingerprint of every source file that can change it
(the plant, the robot's model, control and runtime, the experiments). Any edit to those files makes a
new key: a stale result is never read. ``PNEUMA_CACHE`` names the directory (default
``$XDG_CACHE_HOME/pneuma`` or ``~/.cache/pneuma``); ``PNEUMA_CACHE=off`` computes every time.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

SOURCES = ("sim", "robot/model", "robot/control", "robot/runtime", "robot/io", "robot/experiments")
"""The packages (relative to pneuma's root) whose code an identification's result depends on."""
OFF = "off"


def cache_dir() -> Path | None:
    """Where results are kept, or None when ``PNEUMA_CACHE=off``."""
    env = os.environ.get("PNEUMA_CACHE", "")
    if env == OFF:
        return None
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "pneuma"


@cache
def code_fingerprint() -> str:
    """A digest of every source file of :data:`SOURCES` (path and bytes), in a fixed order."""
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for pkg in SOURCES:
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cached(
    kind: str, key: str, compute: Callable[[], T], dump: Callable[[T], dict], load: Callable[[dict], T]
) -> T:
    """``compute()``, or what it returned before for this ``kind`` and ``key`` with this code.
    A missing, unreadable or malformed entry is computed again; writing is atomic (a rename), so two
    processes computing the same entry at once each leave a whole file."""
    where = cache_dir()
    if where is None:
        return compute()
    path = where / kind / f"{key}-{code_fingerprint()}.json"
    try:
        return load(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    value = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, suffix=".tmp", delete=False) as f:
            json.dump(dump(value), f)
        os.replace(f.name, path)
    except OSError:
        pass  # a read-only home: the result is still returned, only not kept
    return value
