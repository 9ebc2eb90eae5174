"""``pneuma replay``: a recording played back on Zenoh as if it were the robot (it takes no commands)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from pneuma.robot.errors import ParameterError

if TYPE_CHECKING:
    from pneuma.robot.cli.up_cmd import Stack


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.mcap", type=Path, help="a recording (pneuma record)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, 0.01 to 100 (default 1)")
    p.add_argument(
        "--listen", metavar="ENDPOINT", help="listen endpoint (default tcp/127.0.0.1:7447, as the robot's)"
    )
    p.add_argument("--id", help="robot id to replay as (default: the recorded robot's)")
    p.add_argument("--zenoh-config", type=Path, help="a Zenoh config file (routers, other machines, TLS)")
    p.add_argument("--loop", action="store_true", help="start again at the end (default: stop and hold)")
    p.add_argument("--paused", action="store_true", help="start paused (play with replay/control)")
    p.add_argument(
        "--console",
        action="store_true",
        help="also start a console on the replay and print its operator and monitor URLs",
    )
    p.add_argument("--port", type=int, default=8000, help="the console's HTTP port, with --console")


def run(args: argparse.Namespace) -> int:
    import zenoh
    from pneuma.robot.node.config import DEFAULT_ENDPOINT, robot_config
    from pneuma.robot.protocol import REPLAY_CONTROL, check_robot_id
    from pneuma.robot.recording.replay import Replay, check_speed
    from pneuma.robot.recording.writer import RecordingError

    try:
        check_speed(args.speed)
        if args.id is not None:
            check_robot_id(args.id)
    except RecordingError as exc:
        raise ParameterError(f"--{exc}") from None
    except ValueError as exc:
        raise ParameterError(f"--id: {exc}") from None
    if args.zenoh_config is not None and not args.zenoh_config.is_file():
        raise ParameterError(f"--zenoh-config {args.zenoh_config}: no such file")
    try:
        replay = Replay(args.file, args.id, speed=args.speed, loop=args.loop, paused=args.paused)
    except RecordingError as exc:
        raise ParameterError(str(exc)) from None
    rid = replay.id
    replay.on_end = lambda: print(
        f"pneuma replay {rid}: at the end, holding the last frame", file=sys.stderr, flush=True
    )
    where = args.listen or (DEFAULT_ENDPOINT if args.zenoh_config is None else str(args.zenoh_config))
    try:
        session = zenoh.open(robot_config(args.zenoh_config, args.listen))
    except zenoh.ZError as exc:
        replay.close()
        raise ParameterError(f"cannot open the Zenoh session listening on {where}: {exc}") from None
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        try:
            replay.start(session)
        except RecordingError as exc:
            raise ParameterError(str(exc)) from None
        print(
            f"pneuma replay {replay.id}: ready ({args.file}, {replay.duration_s:.1f} s, {replay.messages} "
            f"messages, speed {replay.speed:g}{', looping' if args.loop else ''}; zenoh on {where}; "
            f"control on {replay.id}/{REPLAY_CONTROL})",
            flush=True,
        )
        console = (
            _start_console(args.port, args.listen or DEFAULT_ENDPOINT, replay.id) if args.console else None
        )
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


def _start_console(port: int, endpoint: str, robot_id: str) -> Stack:
    """A ``pneuma server`` on the replay, as ``pneuma up`` starts one on a robot."""
    import time

    from pneuma.robot.cli.up_cmd import READY_TIMEOUT_S, Child, _wait_console
    from pneuma.robot.cli.up_cmd import Stack as ConsoleStack
    from pneuma.server.access.tokens import TokenStore
    from pneuma.server.home import tokens_path
    from pneuma.server.service import check_port_free

    check_port_free("127.0.0.1", port)
    store = TokenStore(tokens_path())
    operator, monitor = store.create("operator", "up-operator"), store.create("monitor", "up-monitor")
    server = Child(
        "server",
        [sys.executable, "-m", "pneuma.robot.cli.main", "server", "--connect", endpoint, "--port", str(port)],
    )
    try:
        deadline = time.monotonic() + READY_TIMEOUT_S
        server.wait_ready(deadline)
        base = f"http://127.0.0.1:{port}"
        _wait_console(base, operator, robot_id, deadline, [server])
    except BaseException:
        server.stop()
        raise
    stack = ConsoleStack([server], base, robot_id, operator, monitor, endpoint)
    print(f"operator: {stack.operator_url}", flush=True)
    print(f"monitor: {stack.monitor_url}", flush=True)
    return stack
