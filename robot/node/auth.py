"""Signing and checking the commander's authenticator (the format: ``robot/protocol/auth.py``).

:class:`Signer` is the sender's side (the console, the project's client): one per credential and
sender name, thread-safe, its counter the wall clock in nanoseconds kept strictly increasing.
:class:`Verifier` is the robot's: the MAC first, then the counter against what it has seen from that
sender, per channel (commands and the servo stream are ordered apart on the network).
:class:`CredentialRing` finds the credential of each robot a console sees.
"""

from __future__ import annotations

import hmac
import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.node.credential import Credential, CredentialError, default_path, load
from pydantic import ValidationError

_SENDER = re.compile(P.SENDER_PATTERN)
MAX_SENDERS = 256
"""Senders whose counters the robot remembers, per channel; the least recently heard is forgotten
first, and the robot then takes no counter at or below the highest it had seen from it."""


def check_sender(name: str) -> str:
    if not _SENDER.match(name):
        raise ValueError(f"sender name {name!r}: 1-100 letters, digits or '_.:@-'")
    return name


class Signer:
    """Attaches the authenticator of ``sender`` to what it sends with ``credential``."""

    def __init__(self, credential: Credential, sender: str) -> None:
        self.credential = credential
        self.sender = check_sender(sender)
        self._lock = threading.Lock()
        self._last = 0

    def _counter(self) -> int:
        with self._lock:
            self._last = max(self._last + 1, time.time_ns())
            return self._last

    def attachment(self, key_expr: str, payload: bytes, sender: str | None = None) -> bytes:
        """The attachment for ``payload`` on ``key_expr``, signed as ``sender`` (default: the
        signer's own name), e.g. a console signing for the operator who sent the command."""
        name = self.sender if sender is None else check_sender(sender)
        counter = self._counter()
        mac = P.compute_mac(self.credential.key, key_expr, payload, name, counter)
        return P.Authenticator(sender=name, counter=counter, mac=mac).to_attachment()


@dataclass(frozen=True)
class Verdict:
    ok: bool
    sender: str = ""
    """The authenticated sender (when ok)."""
    failure: P.AuthFailure | None = None
    reason: str = ""
    """Why it was refused, for the reply and the event."""


@dataclass
class _Window:
    highest: int
    seen: set[int] = field(default_factory=set)


class Verifier:
    """The robot's check of every authenticator. ``floor_ns``: counters at or below it are refused
    (default: now, the robot's start, so nothing captured before it can be replayed to it)."""

    def __init__(self, key: bytes, floor_ns: int | None = None, window_ns: int = P.REPLAY_WINDOW_NS) -> None:
        self._key = key
        self.floor_ns = time.time_ns() if floor_ns is None else floor_ns
        self.window_ns = window_ns
        self._windows: dict[tuple[str, str], _Window] = {}
        self._floors: dict[str, int] = {}
        self._lock = threading.Lock()

    def check(self, channel: str, key_expr: str, payload: bytes, attachment: bytes | None) -> Verdict:
        if not attachment:
            return _refuse(
                P.AuthFailure.MISSING,
                "no authenticator attached: the robot takes commands and setpoints only from a holder "
                "of its commander credential",
            )
        if len(attachment) > P.MAX_ATTACHMENT_BYTES:
            return _refuse(
                P.AuthFailure.MALFORMED,
                f"a {len(attachment)}-byte attachment, longer than any authenticator "
                f"({P.MAX_ATTACHMENT_BYTES} bytes)",
            )
        try:
            auth = P.Authenticator.model_validate_json(attachment)
        except ValidationError as exc:
            return _refuse(
                P.AuthFailure.MALFORMED,
                f"the attachment is not an authenticator {{v: 1, sender, counter, mac}} "
                f"({P.describe_validation(exc)})",
            )
        expected = P.compute_mac(self._key, key_expr, payload, auth.sender, auth.counter)
        if not hmac.compare_digest(expected, auth.mac):
            return _refuse(
                P.AuthFailure.BAD_MAC,
                f"the MAC of {auth.sender!r} does not match: not made with this robot's commander "
                "credential, or the message was altered",
            )
        with self._lock:
            why = self._replayed(channel, auth.sender, auth.counter)
        if why:
            return _refuse(P.AuthFailure.REPLAYED, f"{auth.sender!r}: {why}")
        return Verdict(True, auth.sender)

    def _replayed(self, channel: str, sender: str, counter: int) -> str:
        """Why ``counter`` is refused (empty: taken, and remembered)."""
        floor = self._floors.get(channel, self.floor_ns)
        w = self._windows.get((channel, sender))
        if w is None and counter <= floor:
            behind_s = (floor - counter) / 1e9
            return (
                f"counter {counter} from before the robot started ({floor}): a message replayed from "
                f"earlier, or the sender's clock {behind_s:.3f} s behind the robot's"
            )
        if w is not None:
            if counter in w.seen:
                return f"counter {counter} already used: a message replayed"
            if counter <= w.highest - self.window_ns:
                return (
                    f"counter {counter} {(w.highest - counter) / 1e9:.3f} s older than the newest "
                    f"({w.highest}): a message replayed or held back"
                )
        if w is None:
            self._forget_one(channel)
            w = self._windows[(channel, sender)] = _Window(counter)
        else:  # most recently heard last: the first is the one to forget
            self._windows[(channel, sender)] = self._windows.pop((channel, sender))
        w.seen.add(counter)
        if counter > w.highest:
            w.highest = counter
            if len(w.seen) > 512:
                w.seen = {c for c in w.seen if c > counter - self.window_ns}
        return ""

    def _forget_one(self, channel: str) -> None:
        mine = [k for k in self._windows if k[0] == channel]
        if len(mine) < MAX_SENDERS:
            return
        oldest = mine[0]
        gone = self._windows.pop(oldest)
        self._floors[channel] = max(self._floors.get(channel, self.floor_ns), gone.highest)


def _refuse(failure: P.AuthFailure, reason: str) -> Verdict:
    return Verdict(False, failure=failure, reason=reason)


class CredentialRing:
    """The commander credential of each robot, for a console: files given by name (each names its
    robot), else ``PNEUMA_HOME/robots/<id>/commander.key``; a file is read again when it changes
    (checked at most once a second), so a credential issued after the console started is found."""

    RECHECK_S = 1.0

    def __init__(self, files: list[Path] | None = None, home: Path | None = None) -> None:
        self._home = home
        self._given: dict[str, Path] = {}
        for path in files or []:
            cred = load(path)  # refused now, at start, if unreadable or not private
            if cred.robot_id in self._given:
                first = self._given[cred.robot_id]
                raise CredentialError(f"two credentials for robot {cred.robot_id}: {first} and {path}")
            self._given[cred.robot_id] = path
        self._cache: dict[str, tuple[float, tuple[int, int, int] | None, Credential | None, str]] = {}
        self._lock = threading.Lock()

    def path(self, robot_id: str) -> Path:
        return self._given.get(robot_id) or default_path(robot_id, self._home)

    def get(self, robot_id: str) -> tuple[Credential | None, str]:
        """(the credential, "") or (None, why there is none)."""
        now = time.monotonic()
        with self._lock:
            cached = self._cache.get(robot_id)
            if cached is not None and now - cached[0] < self.RECHECK_S:
                return cached[2], cached[3]
            path = self.path(robot_id)
            try:
                st = path.stat()
                sig: tuple[int, int, int] | None = (st.st_ino, st.st_size, st.st_mtime_ns)
            except OSError:
                sig = None
            if cached is not None and sig is not None and sig == cached[1]:
                cred, why = cached[2], cached[3]
            elif sig is None:
                cred, why = None, f"no commander credential for robot {robot_id} at {path}"
            else:
                try:
                    cred, why = load(path, robot_id), ""
                except CredentialError as exc:
                    cred, why = None, str(exc)
            self._cache[robot_id] = (now, sig, cred, why)
            return cred, why
