"""``pneuma record``: everything a robot publishes, into an MCAP file, until a duration or Ctrl-C."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pneuma.robot.cli.common import (
    ENDPOINT_TEXT,
    add_connect_option,
    add_network_options,
    add_zenoh_config_option,
    check_id,
    check_zenoh_config,
    listen_where,
    network,
    open_connected,
    stop_on_signals,
)
from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="FILE.mcap", type=Path, required=True, help="the MCAP file to write")
    p.add_argument("--duration", metavar="S", type=float, help="stop after S seconds (default: at Ctrl-C)")
    p.add_argument("--id", default="arm1", help="robot id (default arm1)")
    add_connect_option(p, f"the robot (or a router) to connect to (default {ENDPOINT_TEXT})")
    add_zenoh_config_option(p)
    add_network_options(p, "monitor: a recorder only subscribes")
    p.add_argument(
        "--compression",
        choices=["auto", "zstd", "lz4", "none"],
        default="auto",
        help="chunk compression (default auto: zstd, else lz4, else none)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.node.config import DEFAULT_ENDPOINT
    from pneuma.robot.recording.writer import Recorder, RecordingError

    check_id(args.id)
    if args.duration is not None and not 0.0 < args.duration <= 7 * 86400.0:
        raise ParameterError(f"--duration {args.duration:g}: give seconds, more than 0")
    if args.out.exists() and not args.overwrite:
        raise ParameterError(f"--out {args.out} exists: choose another file, or --overwrite")
    if not args.out.parent.is_dir():
        raise ParameterError(f"--out {args.out}: no such directory {args.out.parent}")
    check_zenoh_config(args.zenoh_config)
    endpoint = args.connect or DEFAULT_ENDPOINT
    try:
        recorder = Recorder(compression=args.compression)
    except RecordingError as exc:
        raise ParameterError(str(exc)) from None
    router, tls = network(args, "monitor")
    session = open_connected(endpoint, args.zenoh_config, timestamped=True, router=router, tls=tls)
    where = listen_where(endpoint, args.zenoh_config, router, tls)
    stop = stop_on_signals()
    try:
        try:
            recorder.start(session, args.id, args.out, require_info=True)
        except RecordingError as exc:
            raise ParameterError(f"{exc} (connected to {where})") from None
        until = f"for {args.duration:g} s" if args.duration else "until Ctrl-C"
        print(
            f"pneuma record {args.id}: recording to {args.out} ({recorder.compression}) {until}",
            flush=True,
        )
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not stop.wait(0.1 if deadline is None else max(0.0, min(0.1, deadline - time.monotonic()))):
            if deadline is not None and time.monotonic() >= deadline:
                break
        summary = recorder.stop()
    finally:
        if recorder.running:
            recorder.stop()
        session.close()
    print(summary.format(), flush=True)
    if summary.missing:
        print(
            f"pneuma record {args.id}: {summary.missing} message(s) missing: see GAPS above",
            file=sys.stderr,
            flush=True,
        )
    return 0
