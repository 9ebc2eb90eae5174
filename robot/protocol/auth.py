"""The commander's authenticator: the Zenoh attachment of every command and every servo setpoint.

The robot takes a command (a ``cmd/<verb>`` query) or a pivot setpoint (a ``pivot/servo_jp`` put)
only from a holder of its commander credential: a random 256-bit key that ``pneuma robot`` keeps
under ``PNEUMA_HOME`` (``robot/node/credential.py``). The sender attaches an :class:`Authenticator`,
compact JSON of at most ``MAX_ATTACHMENT_BYTES``:

    {"v": 1, "sender": "console:alice", "counter": 1718000000123456789, "mac": "<64 hex digits>"}

``mac`` is HMAC-SHA256 (RFC 2104, Python's ``hmac``) with the key over :func:`mac_message`: the key
expression the message travels on, the sender's name, the counter and the payload, so that a
message cannot be moved to another key or robot, given another sender's name, or altered. The
``counter`` strictly increases from message to message of one sender (``pneuma`` senders use their
wall clock in nanoseconds, kept strictly increasing): the robot refuses a counter it has seen from
that sender, one more than ``REPLAY_WINDOW_NS`` older than the newest it has seen from it, and one
from before the robot started (nanoseconds since the epoch by the robot's clock), so a captured
message replayed, now or to a later run of the robot, is refused. The name is the credential
holder's word for who sent it: the robot records it in ``command_log``.

A refusal names an :class:`AuthFailure`: a command gets an error reply ``unauthorised (<failure>):
...`` and the robot an ``unauthorised`` event; a refused setpoint is dropped with the same event
(rate-limited). Reading needs no credential: subscriptions and ``info`` are open.
"""

from __future__ import annotations

import hashlib
import hmac
from enum import StrEnum
from typing import Literal

from pneuma.robot.protocol.keys import AUTH_SCHEME
from pneuma.robot.protocol.messages import Message
from pydantic import Field

MAX_ATTACHMENT_BYTES = 256
"""The longest authenticator (a 100-character name, a 19-digit counter, 64 hex digits) is 222 bytes."""
SENDER_PATTERN = r"^[A-Za-z0-9_.:@-]{1,100}$"
"""A sender's name, 1-100 characters: ``console:alice``, ``script:lab-pc``; no spaces, quotes or controls."""
MAX_COUNTER = 2**63 - 1
REPLAY_WINDOW_NS = 2_000_000_000
"""How far below the newest counter of a sender a counter not yet seen from it is still taken:
commands sent at once from several threads of one sender may arrive out of order."""


class AuthFailure(StrEnum):
    """Why the robot refused a message's authenticator."""

    MISSING = "missing"
    """No attachment: the sender does not hold (or did not present) the commander credential."""
    MALFORMED = "malformed"
    """An attachment that is not an :class:`Authenticator` (e.g. a bare name, as before version 2)."""
    BAD_MAC = "bad_mac"
    """The MAC does not match: another key, or the key expression, payload, name or counter altered."""
    REPLAYED = "replayed"
    """A valid MAC on a counter already used, too old, or from before the robot started."""


class Authenticator(Message):
    """The attachment that proves a command or setpoint comes from the robot's commander."""

    v: Literal[1] = 1
    sender: str = Field(pattern=SENDER_PATTERN)
    counter: int = Field(ge=1, le=MAX_COUNTER)
    mac: str = Field(pattern=r"^[0-9a-f]{64}$", description="HMAC-SHA256 of mac_message, hex")

    def to_attachment(self) -> bytes:
        return self.model_dump_json().encode("ascii")


def mac_message(key_expr: str, payload: bytes, sender: str, counter: int) -> bytes:
    """The bytes the MAC covers: ``AUTH_SCHEME``, the key expression, the sender, the counter (decimal)
    and the payload, each preceded by its length (8 bytes, big-endian), so that no two different
    messages give the same bytes."""
    parts = (AUTH_SCHEME.encode(), key_expr.encode(), sender.encode(), str(counter).encode(), payload)
    return b"".join(len(p).to_bytes(8, "big") + p for p in parts)


def compute_mac(key: bytes, key_expr: str, payload: bytes, sender: str, counter: int) -> str:
    """HMAC-SHA256 of :func:`mac_message` with ``key``, as 64 hex digits."""
    return hmac.new(key, mac_message(key_expr, payload, sender, counter), hashlib.sha256).hexdigest()
