"""``pneuma replay``: a recording played back on Zenoh as if it were the robot (it takes no commands)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pneuma.robot.cli.common import (
    CONSOLE_PORT,
    add_listen_option,
    add_network_options,
    add_zenoh_config_option,
    check_id,
    check_zenoh_config,
    listen_where,
    network,
    network_argv,
    open_listening,
    stop_on_signals,
)
from pneuma.robot.cli.stack import start_console
from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.mcap", type=Path, help="a recording (pneuma record)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, 0.01 to 100 (default 1)")
    add_listen_option(p, "as the robot's")
    p.add_argument("--id", help="robot id to replay as (default: the recorded robot's)")
    add_zenoh_config_option(p)
    add_network_options(p, "robot-<id> of the id it replays as")
    p.add_argument("--loop", action="store_true", help="start again at the end (default: stop and hold)")
    p.add_argument("--paused", action="store_true", help="start paused (play with replay/control)")
    p.add_argument(
        "--console",
        action="store_true",
        help="also start a console on the replay and print its operator and monitor URLs",
    )
    p.add_argument(
        "--port",
        type=int,
        default=CONSOLE_PORT,
        help=f"the console's HTTP port, with --console (default {CONSOLE_PORT})",
    )


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.node.config import DEFAULT_ENDPOINT
    from pneuma.robot.protocol import REPLAY_CONTROL
    from pneuma.robot.recording.replay import Replay, check_speed
    from pneuma.robot.recording.writer import RecordingError

    try:
        check_speed(args.speed)
    except RecordingError as exc:
        raise ParameterError(f"--{exc}") from None
    if args.id is not None:
        check_id(args.id)
    check_zenoh_config(args.zenoh_config)
    try:
        replay = Replay(args.file, args.id, speed=args.speed, loop=args.loop, paused=args.paused)
    except RecordingError as exc:
        raise ParameterError(str(exc)) from None
    rid = replay.id
    replay.on_end = lambda: print(
        f"pneuma replay {rid}: at the end, holding the last frame", file=sys.stderr, flush=True
    )
    try:
        router, tls = network(args, f"robot-{rid}")
        session = open_listening(args.zenoh_config, args.listen, router, tls)
    except ParameterError:
        replay.close()
        raise
    stop = stop_on_signals()
    try:
        try:
            replay.start(session)
        except RecordingError as exc:
            raise ParameterError(str(exc)) from None
        print(
            f"pneuma replay {replay.id}: ready ({args.file}, {replay.duration_s:.1f} s, {replay.messages} "
            f"messages, speed {replay.speed:g}{', looping' if args.loop else ''}; "
            f"zenoh on {listen_where(args.listen, args.zenoh_config, router, tls)}; "
            f"control on {replay.id}/{REPLAY_CONTROL})",
            flush=True,
        )
        console = None
        if args.console:  # a console on the replay, as `pneuma up` starts one on a robot
            console = start_console(
                args.listen or DEFAULT_ENDPOINT, args.port, replay.id, network=network_argv(args, "console")
            )
            console.print_urls()
        try:
            while not stop.wait(0.2):
                if replay.error is not None:
                    raise ParameterError(f"the replay of {args.file} failed: {replay.error}")
                if console is not None:
                    console.check()
        finally:
            if console is not None:
                console.stop()
    finally:
        replay.close()
        session.close()
    print(f"pneuma replay {rid}: stopped", file=sys.stderr, flush=True)
    return 0
