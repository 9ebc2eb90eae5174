"""Zenoh session configuration: loopback-only by default, a file to join a wider network."""

from __future__ import annotations

from pathlib import Path

import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where the robot listens by default: loopback only (Zenoh's own default is every interface)."""


TX_QUEUE_BATCHES = 16
"""Measured: at 10 keys x 1 kHz on a loaded 2-core host, 2 batches lost 56-2352 messages in 6 of 9
runs, 16 lost none in 8 of 8."""


def robot_config(config_file: Path | None = None, listen: str | None = None) -> zenoh.Config:
    """A peer that listens on ``listen`` (default loopback 7447) with multicast scouting off, or the
    given Zenoh config file (routers, other machines, TLS) with ``listen`` added if given."""
    if config_file is not None:
        conf = zenoh.Config.from_file(str(config_file))
        if listen:
            conf.insert_json5("listen/endpoints", f'["{listen}"]')
        return conf
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", f'["{listen or DEFAULT_ENDPOINT}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    # 16 batches of transmit queue (Zenoh's default is 2): a robot process starved of CPU for tens of
    # ms (a shared host) otherwise drops whole bursts of its 1 kHz stream before they leave it
    conf.insert_json5("transport/link/tx/queue/size/data", str(TX_QUEUE_BATCHES))
    return conf


def client_config(connect: str = DEFAULT_ENDPOINT, config_file: Path | None = None) -> zenoh.Config:
    """A peer that connects to the robot (or a router) at ``connect``, listening nowhere."""
    if config_file is not None:
        return zenoh.Config.from_file(str(config_file))
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{connect}"]')
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf
