"""``pneuma router``: a Zenoh router every robot, console, monitor and script joins with ``--router``.

The ``zenohd`` binary is not what runs: this is a router-mode session of Zenoh's Python binding, the
same engine (routing, TLS, access control are Zenoh's own), which the banner says. With ``--certs`` it
listens on ``tls/`` only, requires every peer to show a certificate of the directory's CA (mutual TLS)
and applies the access control of ``robot/node/acl.py`` to the roles whose certificates the
directory holds (a robot added later needs its certificate there and a restart of the router).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from pneuma.robot.cli.common import stop_on_signals
from pneuma.robot.errors import ParameterError

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"
"""Loopback unless told: a router for other machines is given their interface (``--listen``)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help=f"where the router listens (repeatable; default {DEFAULT_LISTEN}; tcp/ becomes tls/ "
        "with --certs)",
    )
    p.add_argument(
        "--certs",
        metavar="DIR",
        type=Path,
        help="mutual TLS and access control: ca.pem, router.pem and router.key from DIR (pneuma certs), "
        "the ACL for every role with a certificate there",
    )
    p.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="a remote site's router: join the site's router at ENDPOINT (repeatable); with --certs it "
        "shows the monitor certificate (read-only at the site) and has no access control of its own",
    )
    p.add_argument(
        "--downsample-on",
        action="append",
        metavar="IFACE",
        help="cut what leaves by this network interface (the slow link to a remote site) to the rates of "
        "robot/node/config.py's REMOTE_RATES_HZ (repeatable; the other interfaces untouched)",
    )
    p.add_argument(
        "--robot",
        action="append",
        metavar="ID",
        default=[],
        help="a robot whose streams --downsample-on cuts (repeatable; the robot-<id> certificates "
        "in --certs are added)",
    )
    p.add_argument("--print-acl", action="store_true", help="print the access-control section and exit")


def run(args: argparse.Namespace) -> int:
    import json

    import zenoh
    from pneuma.robot.node import acl as A  # noqa: N812
    from pneuma.robot.node.certs import CertError, role_files, roles_in
    from pneuma.robot.node.config import router_config

    listen = args.listen or [DEFAULT_LISTEN]
    tls = rules = None
    roles: list[str] = []
    remote = bool(args.connect)
    if args.certs is not None:
        try:
            tls = role_files(args.certs, "monitor" if remote else "router")
        except CertError as exc:
            raise ParameterError(str(exc)) from None
        roles = [r for r in roles_in(args.certs) if r != "router"]
        if not roles:
            raise ParameterError(f"--certs {args.certs}: no role besides the router has a certificate")
        rules = None if remote else A.for_roles(roles)
    if args.print_acl:
        print(json.dumps(rules, indent=2))
        return 0
    try:
        robot_ids = [*args.robot, *(r.removeprefix("robot-") for r in roles if r.startswith("robot-"))]
        conf = router_config(listen, tls, rules, args.connect, args.downsample_on, robot_ids)
        session = zenoh.open(conf)
    except (zenoh.ZError, ValueError) as exc:
        raise ParameterError(f"cannot start the router on {', '.join(listen)}: {exc}") from None
    engine = "zenohd binary not used" if shutil.which("zenohd") else "no zenohd binary here"
    where = ", ".join(json.loads(conf.get_json("listen/endpoints")))
    if remote:
        joined = ", ".join(json.loads(conf.get_json("connect/endpoints")))
        cert = "as monitor: read-only there" if tls is not None else "no certificate"
        access = f"none of its own (a remote site's router, joined to {joined}, {cert})"
    elif rules is None:
        access = "off (no --certs: anyone who reaches it may do anything)"
    else:
        access = ", ".join(roles)
    if args.downsample_on:
        cut = ", ".join(sorted(set(robot_ids)))
        access += f"; downsampling out of {', '.join(args.downsample_on)} for {cut}"
    stop = stop_on_signals()
    print(
        f"pneuma router: ready (a router-mode session of Zenoh's Python binding, {engine}; "
        f"zid {session.zid()}; listening on {where}; access control: {access})",
        flush=True,
    )
    try:
        while not stop.wait(0.5):
            pass
    finally:
        session.close()
        print("pneuma router: stopped", file=sys.stderr, flush=True)
    return 0
