"""``pneuma server``: the console, bridging every robot it finds on Zenoh."""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_PORT = 8000


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--zenoh-config", type=Path, help="a Zenoh config file (routers, other machines, TLS)")
    p.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="a robot or router to connect to (repeatable; default tcp/127.0.0.1:7447)",
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to serve on (default 127.0.0.1; 0.0.0.0 to let other machines watch, behind TLS)",
    )
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"HTTP port (default {DEFAULT_PORT})")


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.errors import ParameterError
    from pneuma.server import service

    if not 1 <= args.port <= 65535:
        raise ParameterError(f"--port {args.port} outside [1, 65535]")
    service.check_port_free(args.host, args.port)
    svc = service.build(args.connect, args.zenoh_config)
    service.serve(svc, args.host, args.port)
    return 0
