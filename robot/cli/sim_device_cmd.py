"""``pneuma sim-device``: the simulated plant as an IO board on Zenoh (raw counts)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", default="arm1", help="the robot id it serves (default arm1)")
    p.add_argument(
        "--connect",
        default="tcp/127.0.0.1:7447",
        help="the robot's endpoint to connect to (default tcp/127.0.0.1:7447)",
    )
    p.add_argument("--zenoh-config", type=Path, help="a Zenoh config file instead of --connect")
    p.add_argument("--rate-hz", type=float, default=1000.0, help="board rate (default 1000)")
    p.add_argument(
        "--watchdog-ms",
        type=float,
        default=30.0,
        help="no valid command this long puts the valves in the safe state (default 30 ms; "
        "raise it only on a host without real-time scheduling)",
    )


def run(args: argparse.Namespace) -> int:
    import zenoh
    from pneuma.robot.node.config import client_config
    from pneuma.robot.protocol import check_robot_id
    from pneuma.sim.device import SimDevice

    try:
        check_robot_id(args.id)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if not 10.0 <= args.rate_hz <= 10_000.0:
        raise ParameterError(f"--rate-hz {args.rate_hz} outside [10, 10000]")
    if args.zenoh_config is not None and not args.zenoh_config.is_file():
        raise ParameterError(f"--zenoh-config {args.zenoh_config}: no such file")
    try:
        session = zenoh.open(client_config(args.connect, args.zenoh_config))
    except zenoh.ZError as exc:
        raise ParameterError(f"cannot open the Zenoh session to {args.connect}: {exc}") from None
    if not 5.0 <= args.watchdog_ms <= 1000.0:
        raise ParameterError(f"--watchdog-ms {args.watchdog_ms} outside [5, 1000]")
    device = SimDevice(session, args.id, args.rate_hz, watchdog_s=args.watchdog_ms / 1e3)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    loop = threading.Thread(target=device.run, args=(stop,), name="sim-device", daemon=True)
    loop.start()
    print(f"pneuma sim-device {args.id}: ready ({args.rate_hz:g} Hz, raw IO on {args.connect})", flush=True)
    try:
        while not stop.wait(0.2):
            pass
    finally:
        stop.set()
        loop.join(timeout=1.0)
        device.close()
        session.close()
        print(
            f"pneuma sim-device {args.id}: stopped (watchdog trips: {device.watchdog_trips})",
            file=sys.stderr,
            flush=True,
        )
    return 0
