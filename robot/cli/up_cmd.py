"""``pneuma up``: a simulated robot and the console, as two processes, ready to open in a browser;
with ``--robots N``, N simulated robots ``arm1``..``armN`` and the console behind one router (its
own ``pneuma router`` on ``--zenoh-listen``, or the one ``--router`` names)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from typing import Any

from pneuma.robot.cli.common import (
    CONSOLE_PORT,
    ENDPOINT_TEXT,
    add_calibration_option,
    add_network_options,
    add_tls_options,
    load_calibrations,
    network,
    network_argv,
    stop_on_signals,
)
from pneuma.robot.cli.stack import start_sim_stack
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
    p.add_argument(
        "--robots",
        type=int,
        default=1,
        metavar="N",
        help="N simulated robots, arm1..armN, behind one router: its own on --zenoh-listen unless "
        "--router names one (default 1; with --certs, DIR needs robot-arm1..robot-armN)",
    )


def run(args: argparse.Namespace) -> int:
    from pneuma.server import tls

    stop = stop_on_signals()
    load_calibrations(args.calibration)  # a bad file is refused before anything starts
    files = tls.from_args(args, args.host)  # a bad --cert/--key too
    robot_args = [a for path in args.calibration for a in ("--calibration", str(path.resolve()))]
    if args.role:
        raise ParameterError("pneuma up --role: its robot is robot-<id> and its console console")
    if not 1 <= args.robots <= MAX_ROBOTS:
        raise ParameterError(f"--robots {args.robots} outside [1, {MAX_ROBOTS}]")
    if args.robots > 1 and args.id != "arm1":
        raise ParameterError(f"--robots {args.robots} names them arm1..arm{args.robots}: drop --id")
    ids = [f"arm{i}" for i in range(1, args.robots + 1)] if args.robots > 1 else [args.id]
    for rid in ids:  # a missing certificate is refused before anything starts
        network(args, f"robot-{rid}")
    network(args, "console")
    if args.robots > 1:
        stack = _start_fleet(args, ids, files, robot_args)
    else:
        nets = (network_argv(args), network_argv(args))
        stack = start_sim_stack(
            args.port,
            args.host,
            args.id,
            args.zenoh_listen,
            args.instrument,
            robot_args,
            tls=files,
            network=nets,
        )
    try:
        for rid in ids:
            dataclasses.replace(stack, robot_id=rid).print_urls()
        print(
            f"console: {stack.base}/?token={stack.operator_token}  (Ctrl-C stops them all)",
            file=sys.stderr,
            flush=True,
        )
        while not stop.wait(0.2):
            stack.check()
        return 0
    finally:
        stack.stop()
        print("pneuma up: stopped", file=sys.stderr, flush=True)


MAX_ROBOTS = 8
"""A demo's worth: each simulated robot takes about a fifth of a core at 1 kHz (docs/performance.md)."""


def _start_fleet(args: argparse.Namespace, ids: list[str], files: Any, robot_args: list[str]) -> Any:
    """A router (unless ``--router``), the robots ``ids`` through it, and the console on it, ready."""
    from pneuma.robot.cli.common import CONSOLE_SERVO_TIMEOUT_MS, READY_TIMEOUT_S
    from pneuma.robot.cli.stack import PNEUMA, Child, start_console
    from pneuma.server.service import check_port_free

    check_port_free(args.host, args.port)  # named before anything starts
    certs = [] if args.certs is None else ["--certs", str(args.certs.resolve())]
    deadline = time.monotonic() + READY_TIMEOUT_S
    children: list[Child] = []
    try:
        router = args.router
        if router is None:
            router = args.zenoh_listen
            children.append(Child("router", [*PNEUMA, "router", "--listen", router, *certs]))
            children[-1].wait_ready(deadline)
        for rid in ids:
            argv = [
                "robot", "--id", rid, "--router", router, *certs, "--instrument", args.instrument,
                "--servo-timeout-ms", f"{CONSOLE_SERVO_TIMEOUT_MS:g}", *robot_args,
            ]  # fmt: skip
            children.append(Child(rid, [*PNEUMA, *argv]))
        for c in children:
            c.wait_ready(deadline)
        stack = start_console(
            router, args.port, ids[0], args.host, tls=files, network=["--router", router, *certs]
        )
    except BaseException:
        for c in reversed(children):
            c.stop()
        raise
    stack.children[:0] = children  # stopped after the console, the router last
    return stack
