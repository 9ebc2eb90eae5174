"""``pneuma server``: the console, bridging every robot it finds on Zenoh."""

from __future__ import annotations

import argparse
from pathlib import Path

from pneuma.robot.cli.common import (
    CONSOLE_PORT,
    ENDPOINT_TEXT,
    add_connect_option,
    add_network_options,
    add_tls_options,
    add_zenoh_config_option,
    check_port,
    freeze_heap,
    network,
)
from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_zenoh_config_option(p)
    add_connect_option(
        p, f"a robot or router to connect to (repeatable; default {ENDPOINT_TEXT})", repeatable=True
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to serve on (default 127.0.0.1; 0.0.0.0 to let other machines watch, behind TLS)",
    )
    p.add_argument("--port", type=int, default=CONSOLE_PORT, help=f"HTTP port (default {CONSOLE_PORT})")
    add_tls_options(p)
    add_network_options(p, "console; monitor for a console that only watches")
    p.add_argument(
        "--robot-credential",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="a robot's commander credential (repeatable, one per robot; default for each robot: "
        "PNEUMA_HOME/robots/<id>/commander.key, which pneuma robot keeps there)",
    )


def run(args: argparse.Namespace) -> int:
    from pneuma.server import service, tls

    check_port(args.port)
    service.check_port_free(args.host, args.port)
    files = tls.from_args(args, args.host)
    router, zenoh_tls = network(args, "console")
    if router and args.connect:
        raise ParameterError(
            f"--router {router} and --connect: give one (through a router it reaches every robot)"
        )
    svc = service.build(
        args.connect, args.zenoh_config, robot_credentials=args.robot_credential, router=router, tls=zenoh_tls
    )
    freeze_heap()
    service.serve(svc, args.host, args.port, tls=files)
    return 0
