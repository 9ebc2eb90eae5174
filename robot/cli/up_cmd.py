"""``pneuma up``: a simulated robot and the console, as two processes, ready to open in a browser."""

from __future__ import annotations

import argparse
import sys

from pneuma.robot.cli.common import (
    CONSOLE_PORT,
    ENDPOINT_TEXT,
    add_calibration_option,
    add_network_options,
    add_tls_options,
    load_calibrations,
    network,
    network_argv,
    start_sim_stack,
    stop_on_signals,
)
from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", type=int, default=CONSOLE_PORT, help=f"HTTP port (default {CONSOLE_PORT})")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    p.add_argument("--id", default="arm1", help="the simulated robot's id (default arm1)")
    p.add_argument(
        "--zenoh-listen",
        default=ENDPOINT_TEXT,
        metavar="ENDPOINT",
        help=f"where the robot listens and the console connects (default {ENDPOINT_TEXT})",
    )
    p.add_argument("--instrument", choices=["wrist-forceps", "grasper"], default="wrist-forceps")
    add_calibration_option(p)
    add_tls_options(p)
    add_network_options(p, "robot-<id> for the robot, console for the console; --role is not taken")


def run(args: argparse.Namespace) -> int:
    from pneuma.server import tls

    stop = stop_on_signals()
    load_calibrations(args.calibration)  # a bad file is refused before anything starts
    files = tls.from_args(args, args.host)  # a bad --cert/--key too
    robot_args = [a for path in args.calibration for a in ("--calibration", str(path.resolve()))]
    if args.role:
        raise ParameterError("pneuma up --role: its robot is robot-<id> and its console console")
    network(args, f"robot-{args.id}")  # a missing certificate is refused before anything starts
    network(args, "console")
    nets = (network_argv(args), network_argv(args))
    stack = start_sim_stack(
        args.port, args.host, args.id, args.zenoh_listen, args.instrument, robot_args, tls=files, network=nets
    )
    try:
        stack.print_urls()
        print(
            f"console: {stack.base}/?token={stack.operator_token}  (Ctrl-C stops both)",
            file=sys.stderr,
            flush=True,
        )
        while not stop.wait(0.2):
            stack.check()
        return 0
    finally:
        stack.stop()
        print("pneuma up: stopped", file=sys.stderr, flush=True)
