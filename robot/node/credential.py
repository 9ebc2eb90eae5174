"""The robot's commander credential: a random 256-bit key in a file its user alone may read.

``pneuma robot`` reads ``PNEUMA_HOME/robots/<id>/commander.key``, and issues it the first time (mode
0600, in directories of mode 0700); ``--credential FILE`` names another file. Whoever may command the
robot (the console, a script with the project's client) presents it: every command and setpoint
carries an HMAC made with the key (``robot/protocol/auth.py``). Copying the file to another machine
(and nowhere else) lets a console there command the robot.

The file is JSON::

    {"format": "pneuma-commander-credential", "version": 1, "robot_id": "arm1",
     "key": "<32 random bytes, base64url>", "created": "2025-01-01T00:00:00Z"}

A file that group or others may read or write, that is not a regular file, or that another user
owns, is refused with the command that fixes it (``chmod 600 FILE``).
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import secrets
import stat
import time
from dataclasses import dataclass, field
from pathlib import Path

from pneuma.robot.errors import ParameterError
from pneuma.robot.home import pneuma_home
from pneuma.robot.protocol import check_robot_id

FORMAT = "pneuma-commander-credential"
VERSION = 1
KEY_BYTES = 32
"""256 bits, the size of HMAC-SHA256's output (RFC 2104 section 3: no less than that)."""
MAX_FILE_BYTES = 4096


class CredentialError(ParameterError):
    """A credential file that is missing, malformed, or readable by others than its user."""


@dataclass(frozen=True)
class Credential:
    robot_id: str
    key: bytes = field(repr=False)
    path: Path | None = None


def default_path(robot_id: str, home: Path | None = None) -> Path:
    """``PNEUMA_HOME/robots/<id>/commander.key``."""
    return (home or pneuma_home()) / "robots" / check_robot_id(robot_id) / "commander.key"


def load(path: Path, robot_id: str | None = None) -> Credential:
    """The credential in ``path``, checked: its user's alone, well formed, for ``robot_id`` if given."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        raise CredentialError(f"credential {path}: no such file") from None
    except OSError as exc:
        raise CredentialError(f"credential {path}: cannot open it ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        _check_private(path, st)
        raw = f.read(MAX_FILE_BYTES + 1)
    if len(raw) > MAX_FILE_BYTES:
        raise CredentialError(f"credential {path}: longer than {MAX_FILE_BYTES} bytes; not a credential")
    try:
        data = json.loads(raw)
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"format is not {FORMAT!r}")
        if data.get("version") != VERSION:
            raise ValueError(f"version {data.get('version')!r}, this Pneuma reads version {VERSION}")
        key = base64.urlsafe_b64decode(str(data["key"]) + "==")
        rid = check_robot_id(str(data["robot_id"]))
    except (ValueError, KeyError, TypeError) as exc:
        raise CredentialError(f"credential {path}: malformed ({exc}); issue a new one") from None
    if len(key) != KEY_BYTES:
        raise CredentialError(f"credential {path}: a {len(key)}-byte key, expected {KEY_BYTES}")
    if robot_id is not None and rid != robot_id:
        raise CredentialError(f"credential {path} is robot {rid}'s, not robot {robot_id}'s")
    return Credential(rid, key, path)


def _check_private(path: Path, st: os.stat_result) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise CredentialError(f"credential {path}: not a regular file")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise CredentialError(f"credential {path}: owned by user {st.st_uid}, not by this user")
    if st.st_mode & 0o077:
        raise CredentialError(
            f"credential {path}: mode {stat.S_IMODE(st.st_mode):04o} lets others than its user read or "
            f"write it; a commander credential must be its user's alone: chmod 600 {path}"
        )


def issue(path: Path, robot_id: str) -> Credential:
    """A new random key written to ``path`` (mode 0600), which must not exist: if another process
    issued it first, that one is loaded instead (no two keys for one file)."""
    check_robot_id(robot_id)
    path.parent.parent.mkdir(parents=True, exist_ok=True, mode=0o700)  # PNEUMA_HOME/robots
    path.parent.mkdir(exist_ok=True, mode=0o700)
    key = secrets.token_bytes(KEY_BYTES)
    created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    body = {
        "format": FORMAT,
        "version": VERSION,
        "robot_id": robot_id,
        "key": base64.urlsafe_b64encode(key).decode().rstrip("="),
        "created": created,
    }
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.fchmod(fd, 0o600)  # whatever the umask
        with os.fdopen(fd, "w") as f:
            json.dump(body, f)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        try:
            os.link(tmp, path)  # atomic, and fails if the file exists
        except FileExistsError:
            return load(path, robot_id)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return Credential(robot_id, key, path)


def load_or_issue(robot_id: str, path: Path | None = None) -> tuple[Credential, bool]:
    """``path`` (which must exist) or the default file (issued if missing): (credential, issued)."""
    if path is not None:
        return load(path, robot_id), False
    default = default_path(robot_id)
    if default.exists():
        return load(default, robot_id), False
    return issue(default, robot_id), True
