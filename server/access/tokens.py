"""Access tokens: random, shown once, stored only as their SHA-256, compared in constant time.

A token is ``pn_<role initial>_<43 url-safe characters>`` (256 random bits). The store is a JSON file
(``PNEUMA_HOME/tokens.json``, mode 0600) of ``{name, role, sha256, created}``; the server re-reads it
when it changes, so a token made by ``pneuma token`` works at once and a revoked one stops working.
A fast hash suffices: the tokens are random, not passwords, so there is nothing to brute-force.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import threading
import time
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from pneuma.robot.errors import ParameterError


class Role(StrEnum):
    OPERATOR = "operator"
    """May command (while holding the robot's lease) and read."""
    MONITOR = "monitor"
    """May only read."""


@dataclass(frozen=True)
class Identity:
    name: str
    role: Role

    @property
    def can_command(self) -> bool:
        return self.role == Role.OPERATOR


def _digest(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def _check_name(name: str) -> str:
    if not name or len(name) > 64 or not all(c.isalnum() or c in "-_.@" for c in name):
        raise ParameterError(f"token name {name!r}: 1-64 letters, digits or '-_.@'")
    return name


class TokenStore:
    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()
        self._mtime: tuple[int, int, int] | None = None
        self._entries: list[dict[str, str]] = []

    # ------------------------------------------------------------------------------ storage
    def _load(self) -> None:
        try:
            mtime = _signature(self.path.stat())
        except FileNotFoundError:
            self._entries, self._mtime = [], None
            return
        if mtime == self._mtime:
            return
        try:
            data = json.loads(self.path.read_text())
            entries = [e for e in data.get("tokens", []) if {"name", "role", "sha256"} <= set(e)]
        except (ValueError, AttributeError) as exc:
            raise ParameterError(
                f"{self.path}: not a token store ({exc}); delete it to start afresh"
            ) from None
        self._entries, self._mtime = entries, mtime

    def _save(self) -> None:
        tmp = self.path.with_suffix(".tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.fchmod(fd, 0o600)  # O_CREAT keeps the mode of a leftover temporary file
        with os.fdopen(fd, "w") as f:
            json.dump({"version": 1, "tokens": self._entries}, f, indent=1)
        os.replace(tmp, self.path)
        self._mtime = _signature(self.path.stat())

    # --------------------------------------------------------------------------------- use
    def create(self, role: Role | str, name: str | None = None, replace: bool = True) -> str:
        """A new token for ``role``; returns it (the only time it is seen). A token of the same
        name is replaced when ``replace``, refused otherwise."""
        try:
            role = Role(role)
        except ValueError:
            raise ParameterError(f"role {role!r}: use one of {', '.join(r.value for r in Role)}") from None
        name = _check_name(name or f"{role.value}-{secrets.token_hex(3)}")
        token = f"pn_{role.value[0]}_{secrets.token_urlsafe(32)}"
        with self._lock:
            self._load()
            if not replace and any(e["name"] == name for e in self._entries):
                raise ParameterError(f"a token named {name!r} exists; revoke it first or pick another name")
            self._entries = [e for e in self._entries if e["name"] != name]
            self._entries.append(
                {"name": name, "role": role.value, "sha256": _digest(token), "created": _now_iso()}
            )
            self._save()
        return token

    def revoke(self, name: str) -> bool:
        with self._lock:
            self._load()
            before = len(self._entries)
            self._entries = [e for e in self._entries if e["name"] != name]
            if len(self._entries) != before:
                self._save()
                return True
            return False

    def list(self) -> list[dict[str, str]]:
        with self._lock:
            self._load()
            return [{k: e[k] for k in ("name", "role", "created") if k in e} for e in self._entries]

    def verify(self, token: str | None) -> Identity | None:
        """The identity a token stands for, or None. Every entry is compared, in constant time."""
        if not token or len(token) > 200:
            return None
        digest = _digest(token)
        with self._lock:
            self._load()
            entries = list(self._entries)
        found = None
        for e in entries:
            if hmac.compare_digest(digest, e["sha256"]):
                found = e
        if found is None:
            return None
        try:
            return Identity(found["name"], Role(found["role"]))
        except ValueError:
            return None


def _signature(st: os.stat_result) -> tuple[int, int, int]:
    """What tells a changed store file: the mtime alone misses two writes within one timestamp tick
    (coarse file system clocks), but every save replaces the file, so its inode changes too."""
    return (st.st_mtime_ns, st.st_ino, st.st_size)


def _now_iso() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
