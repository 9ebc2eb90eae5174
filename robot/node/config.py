"""Zenoh session configuration, every session's in one place: loopback-only by default; through a
router (``--router EP``, Zenoh client mode: every message crosses the router, whose access control
then sees it); mutual TLS with a role's certificate (``--certs DIR``, ``robot/node/certs.py``); the
router's own (``pneuma router``); or a file to join a network these do not describe."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import zenoh
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.node.publisher import STREAMS
from pneuma.robot.protocol import keys as K  # noqa: N812

if TYPE_CHECKING:
    from pneuma.robot.node.certs import RoleFiles

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where the robot listens by default: loopback only (Zenoh's own default is every interface)."""


TX_QUEUE_BATCHES = 16
"""Measured: at 10 keys x 1 kHz on a loaded 2-core host, 2 batches lost 56-2352 messages in 6 of 9
runs, 16 lost none in 8 of 8."""

ROUTED_LEASE_MS = 500
"""The Zenoh link lease of a router and its clients (Zenoh's default 10 s; keep-alives at a quarter
of it): a router drops a client silent this long, and with it the client's liveliness tokens, so the
console sees a robot whose link is cut gone within 1 s (issue 14; measured in
``tests/robot/node/test_netns_faults.py``). Longer than the 200 ms stalls a link may have."""
RECONNECT_PERIOD_MS = (250, 1000)
"""A client's reconnection attempts to its router: first after 250 ms, then doubling up to 1 s
(Zenoh's default 1-4 s), so a robot is back on the console within 5 s of its link's return."""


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
    listen: list[str],
    tls: RoleFiles | None = None,
    acl: dict[str, Any] | None = None,
    connect: list[str] | None = None,
    downsample_on: list[str] | None = None,
    robot_ids: list[str] | None = None,
) -> zenoh.Config:
    """``pneuma router``: a Zenoh router listening on ``listen`` (``tls/`` with ``tls``, clients
    required to show a certificate of the same CA), with ``acl`` as its ``access_control``;
    joined to the routers at ``connect`` (a remote site's router to its site's); with
    ``downsample_on``, what it sends out of those network interfaces is cut to
    :data:`REMOTE_RATES_HZ`, each of ``robot_ids``' streams on its own (:func:`downsampling`)."""
    conf = _base("router", tls)
    conf.insert_json5("listen/endpoints", _list([_link(e, tls) for e in listen]))
    conf.insert_json5("connect/endpoints", _list([_link(e, tls) for e in connect or []]))
    if downsample_on:
        conf.insert_json5("downsampling", json.dumps(downsampling(downsample_on, robot_ids or [])))
    conf.insert_json5("transport/link/tx/queue/size/data", str(TX_QUEUE_BATCHES))
    conf.insert_json5("transport/link/tx/lease", str(ROUTED_LEASE_MS))
    if acl is not None:
        conf.insert_json5("access_control", json.dumps(acl))
    return conf


REMOTE_RATES_HZ: dict[str, float] = {
    **dict.fromkeys((s for s in STREAMS if s != P.SIM_TRUTH), 10.0),
    P.SIM_TRUTH: 2.0,
    P.PRESSURES: 2.0,
    P.RCM_MEASURED_CP: 2.0,
    P.TIMING: 2.0,
}
"""Highest rate (Hz) of each state key a router sends out of a slow interface (``pneuma router
--downsample-on IFACE``), to monitors at a remote site: the 150 Hz streams at 10 Hz (a monitor's
plots and 3-D view), the simulation's truth, pressures, RCM and loop timing at 2 Hz. Not named, so
never cut: ``operating_state`` (20 Hz, its state, mode and lease), ``events``, ``command_log``,
``info``. Measured: one robot's monitoring at these rates is 0.21-0.25 Mbit/s on the slow link;
at full rate a 1 Mbit/s link carries a third of it, ever later (``tests/robot/node/test_netns_faults.py``,
docs/network.md)."""


def downsampling(interfaces: list[str], robot_ids: list[str]) -> list[dict[str, Any]]:
    """Zenoh's ``downsampling`` section (DEFAULT_CONFIG.json5, 1.x): puts leaving by ``interfaces``
    at :data:`REMOTE_RATES_HZ`; the other interfaces (the robots' own LAN) untouched.

    One rule per robot and key: Zenoh keeps one rate window per rule, shared by every key the rule
    matches, so one rule for all robots (``pneuma/*/arm/measured_js``) would let through only the
    robot that publishes first after each window (measured: two robots at 150 Hz, one at 10 Hz,
    the other at 0). Hence the robots are named."""
    if not interfaces or any(not i or "/" in i for i in interfaces):
        raise ValueError(f"downsampling interfaces {interfaces!r}: give network interface names, e.g. eth1")
    if not robot_ids:
        raise ValueError(
            "downsampling needs the robot ids (robot certificates in --certs, or --robot ID): Zenoh "
            "keeps one rate window per rule, so one rule for every robot would pass one robot's streams"
        )
    rules = [
        {"key_expr": K.key(rid, suffix), "freq": hz}
        for rid in sorted(set(robot_ids))
        for suffix, hz in REMOTE_RATES_HZ.items()
    ]
    return [
        {
            "id": "remote_site",
            "interfaces": list(interfaces),
            "flows": ["egress"],
            "messages": ["put"],
            "rules": rules,
        }
    ]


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
    if mode == "client":  # a router's client: a short lease, quick reconnection
        conf.insert_json5("transport/link/tx/lease", str(ROUTED_LEASE_MS))
        first_ms, max_ms = RECONNECT_PERIOD_MS
        retry = {"period_init_ms": first_ms, "period_max_ms": max_ms, "period_increase_factor": 2}
        conf.insert_json5("connect/retry", json.dumps(retry))
    return conf
