"""``pneuma demo``: run a scripted session against a console, or against a robot and console of its own."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pneuma.robot.cli.common import (
    CONSOLE_PORT,
    CONSOLE_SERVO_TIMEOUT_MS,
    open_connected,
    stop_on_signals,
)
from pneuma.robot.cli.stack import start_sim_stack


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="a shipped session (see --list) or a session file (.toml)")
    p.add_argument("--list", action="store_true", help="list the shipped sessions")
    p.add_argument("--url", help="a running console (everyone watching it sees the session)")
    p.add_argument("--token", help="an operator token for --url")
    p.add_argument("--robot", default="arm1", help="the robot's id (default arm1)")
    p.add_argument(
        "--port",
        type=int,
        default=CONSOLE_PORT,
        help=f"HTTP port of its own console, without --url (default {CONSOLE_PORT})",
    )
    p.add_argument(
        "--zenoh",
        metavar="ENDPOINT",
        help="the robot's Zenoh endpoint, for record steps and --record (default: its own robot's)",
    )
    p.add_argument(
        "--servo-timeout-ms",
        type=float,
        default=CONSOLE_SERVO_TIMEOUT_MS,
        help="without --url: its own robot's pivot-stream watchdog (default "
        f"{CONSOLE_SERVO_TIMEOUT_MS:g} ms, as pneuma up's). Raise it only on a host without real-time "
        "scheduling",
    )
    p.add_argument("--record", type=Path, metavar="FILE.mcap", help="record the whole session")
    p.add_argument(
        "--keep", action="store_true", help="without --url: keep the robot and console running after"
    )


class _Recording:
    """A record step's recorder: the robot's Zenoh stream into an MCAP file."""

    def __init__(self, endpoint: str, robot_id: str, path: Path) -> None:
        self.endpoint, self.robot_id, self.path = endpoint, robot_id, path
        self._rec: object | None = None
        self._session: object | None = None

    def start(self) -> str:
        from pneuma.robot.recording.writer import Recorder

        self._session = open_connected(self.endpoint, None)
        self._rec = Recorder().start(self._session, self.robot_id, self.path)
        return f"recording to {self.path}"

    def stop(self) -> str:
        if self._rec is None:
            return "not recording"
        summary = self._rec.stop()  # type: ignore[attr-defined]
        self._rec = None
        self._session.close()  # type: ignore[union-attr]
        return str(summary.format())


def _stop_on_sigterm() -> None:
    """SIGTERM stops the session as Ctrl-C does, so that its own robot and console (children in
    sessions of their own, which a signal to this process does not reach) are stopped with it."""
    import signal

    def interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.client import connect
    from pneuma.robot.errors import ParameterError
    from pneuma.robot.node.config import DEFAULT_ENDPOINT
    from pneuma.server.demos.catalog import resolve, shipped
    from pneuma.server.demos.runner import Runner, SessionFailedError
    from pneuma.server.demos.steps import load_session

    if args.list:
        for name, path in shipped().items():
            print(f"{name}\t{load_session(path).summary}")
        return 0
    if not args.name:
        raise ParameterError("name a session (pneuma demo --list shows them)")
    session = load_session(resolve(args.name))
    stack = None
    if args.url:
        if not args.token:
            raise ParameterError("--url needs --token (an operator token: pneuma token --role operator)")
        url, token = args.url, args.token
        endpoint = args.zenoh or DEFAULT_ENDPOINT
    else:
        _stop_on_sigterm()
        endpoint = args.zenoh or DEFAULT_ENDPOINT
        stack = start_sim_stack(
            args.port,
            robot_id=args.robot,
            zenoh_listen=endpoint,
            instrument=session.instrument,
            servo_timeout_ms=args.servo_timeout_ms,
        )
        url, token = stack.base, stack.operator_token
        stack.print_urls()
    recording = _Recording(endpoint, args.robot, args.record or Path(f"{session.name}.mcap"))
    try:
        robot = connect(url, token, args.robot)
        print(f"session {session.name}: {session.summary}", flush=True)
        if args.record:
            print(recording.start(), flush=True)
        try:
            results = Runner(robot, session, out=lambda s: print(s, flush=True), recording=recording).run()
        except SessionFailedError as exc:
            print(f"session {session.name} FAILED: {exc}", file=sys.stderr, flush=True)
            return 1
        finally:
            if args.record:
                print(recording.stop(), flush=True)
        total = sum(r.seconds for r in results)
        print(f"session {session.name}: {len(results)} steps ok in {total:.1f} s", flush=True)
        if stack is not None and args.keep:
            print("the robot and console keep running; Ctrl-C stops them", file=sys.stderr, flush=True)
            stop = stop_on_signals()
            while not stop.wait(0.2):
                stack.check()
        return 0
    finally:
        if stack is not None:
            stack.stop()
