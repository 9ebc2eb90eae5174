"""The console's caps, in one place, each with the reason for its value: request bodies and WebSocket
messages from clients, the recordings an operator may start, and the robots a Zenoh peer may
announce."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class WebLimits:
    max_body_bytes: int = 64 * 1024
    """Largest request body. The API's largest body is a pivot setpoint or a command of under 200
    bytes (``{"yaw_rad": ..., "pitch_rad": ..., "depth_m": ..., "roll_rad": ...}``): 64 KiB is over
    300 times that, and small enough to buffer whole when a client sends no Content-Length."""
    max_ws_message_bytes: int = 1024 * 1024
    """Largest WebSocket message a browser may send (uvicorn's default is 16 MiB). The viser client
    sends GUI values, clicks and its camera, each well under 1 KiB; the console's panels use no file
    upload. The other direction (the scene, meshes of a few MiB) is not bounded by this."""


@dataclass(frozen=True)
class RecordingLimits:
    max_bytes: int = 2 * 1024**3
    """A recording stops at 2 GiB. The simulated robot records at about 35 kB/s compressed (870
    messages/s, measured through the console: 520 kB in 15.5 s), so its 2 h cap comes first at about
    250 MB; the size cap is for a robot publishing much faster, or without compression, so that a
    forgotten recording does not fill the disk."""
    max_duration_s: float = 2 * 3600.0
    """A recording stops after 2 h: longer than any bench session in the experiments, short enough
    that a recording left running over a night ends."""
    min_free_bytes: int = 3 * 1024**3
    """A recording starts only with 3 GiB free under PNEUMA_HOME: room for one recording at its size
    cap and 1 GiB left for the audit log, the tokens and the rest of the host."""
    check_period_s: float = 0.5
    """How often a running recording's size and age are checked (the lease ticker's period): at the
    robot's data rate it overshoots the size cap by under 1 MB."""


@dataclass(frozen=True)
class ZenohLimits:
    max_robots: int = 64
    """The most robot ids the console follows at once (liveliness tokens, listed or awaiting their
    info); a token past it is refused and counted. A bench has one or a few robots; each listed one
    costs a viser server, its threads and a few MB: 64 is a room full of robots, and a peer announcing
    thousands of ids costs the console nothing past it."""
    info_attempts: int = 10
    """How many times the console asks a newly announced robot for its info (every
    ``info_retry_s``) before it gives up on it and refuses it (``no_info``): a robot declares its
    info queryable with its liveliness token and answers within a retry; a loaded host within a few
    seconds. The robot is listed again when its token is declared again."""
    info_retry_s: float = 0.5


WEB = WebLimits()
ZENOH = ZenohLimits()
RECORDING = RecordingLimits()
