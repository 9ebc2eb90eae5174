"""Zenoh session configuration, every session's in one place: loopback-only by default; through a
router (``--router EP``, Zenoh client mode: every message crosses the router, whose access control
then sees it); mutual TLS with a role's certificate (``--certs DIR``, ``robot/node/certs.py``); the
router's own (``pneuma router``); or a file to join a network these do not describe."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import zenoh

if TYPE_CHECKING:
    from pneuma.robot.node.certs import RoleFiles

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where the robot listens by default: loopback only (Zenoh's own default is every interface)."""


TX_QUEUE_BATCHES = 16
"""Measured: at 10 keys x 1 kHz on a loaded 2-core host, 2 batches lost 56-2352 messages in 6 of 9
runs, 16 lost none in 8 of 8."""


def robot_config(
    config_file: Path | None = None,
    listen: str | None = None,
    router: str | None = None,
    tls: RoleFiles | None = None,
) -> zenoh.Config:
    """A peer that listens on ``listen`` (default loopback 7447) with multicast scouting off; with
    ``router``, a Zenoh client of that router listening nowhere; with ``tls``, over mutual TLS with
    that role's certificate (``tcp/`` endpoints become ``tls/``). Or the given Zenoh config file with
    ``listen`` added if given."""
    if config_file is not None:
        conf = zenoh.Config.from_file(str(config_file))
        if listen:
            conf.insert_json5("listen/endpoints", _list([listen]))
        return conf
    if router is not None:
        conf = _joined([router], tls, mode="client")
    else:
        conf = _base("peer", tls)
        conf.insert_json5("listen/endpoints", _list([_link(listen or DEFAULT_ENDPOINT, tls)]))
    # 16 batches of transmit queue (Zenoh's default is 2): a robot process starved of CPU for tens of
    # ms (a shared host) otherwise drops whole bursts of its 1 kHz stream before they leave it
    conf.insert_json5("transport/link/tx/queue/size/data", str(TX_QUEUE_BATCHES))
    return conf


def client_config(
    connect: str | list[str] = DEFAULT_ENDPOINT,
    config_file: Path | None = None,
    router: str | None = None,
    tls: RoleFiles | None = None,
) -> zenoh.Config:
    """A peer that connects to the robot (or robots) at ``connect``, listening nowhere; with
    ``router``, a Zenoh client of that router instead; ``tls`` as in :func:`robot_config`."""
    if config_file is not None:
        return zenoh.Config.from_file(str(config_file))
    if router is not None:
        return _joined([router], tls, mode="client")
    return _joined([connect] if isinstance(connect, str) else connect, tls, mode="peer")


def router_config(
    listen: list[str], tls: RoleFiles | None = None, acl: dict[str, Any] | None = None
) -> zenoh.Config:
    """``pneuma router``: a Zenoh router listening on ``listen`` (``tls/`` with ``tls``, clients
    required to show a certificate of the same CA), with ``acl`` as its ``access_control``."""
    conf = _base("router", tls)
    conf.insert_json5("listen/endpoints", _list([_link(e, tls) for e in listen]))
    conf.insert_json5("connect/endpoints", "[]")
    conf.insert_json5("transport/link/tx/queue/size/data", str(TX_QUEUE_BATCHES))
    if acl is not None:
        conf.insert_json5("access_control", json.dumps(acl))
    return conf


def tls_link(endpoint: str) -> str:
    """``tcp/HOST:PORT`` as ``tls/HOST:PORT`` (a ``tls/`` one unchanged); a ValueError for others."""
    proto, sep, rest = endpoint.partition("/")
    if not sep or proto not in ("tcp", "tls"):
        raise ValueError(f"endpoint {endpoint!r}: with certificates give tcp/HOST:PORT or tls/HOST:PORT")
    return f"tls/{rest}"


# ------------------------------------------------------------------------------------ pieces
def _link(endpoint: str, tls: RoleFiles | None) -> str:
    return endpoint if tls is None else tls_link(endpoint)


def _list(items: list[str]) -> str:
    return json.dumps(items)


def _base(mode: str, tls: RoleFiles | None) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if tls is not None:
        section = {
            "root_ca_certificate": str(tls.ca),
            "enable_mtls": True,
            # one certificate a role, for either side of a link
            "listen_certificate": str(tls.cert),
            "listen_private_key": str(tls.key),
            "connect_certificate": str(tls.cert),
            "connect_private_key": str(tls.key),
        }
        conf.insert_json5("transport/link/tls", json.dumps(section))
    return conf


def _joined(connect: list[str], tls: RoleFiles | None, mode: str) -> zenoh.Config:
    conf = _base(mode, tls)
    conf.insert_json5("connect/endpoints", _list([_link(e, tls) for e in connect]))
    conf.insert_json5("listen/endpoints", "[]")
    return conf
