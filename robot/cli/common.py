"""What the subcommands share, in one place: the options several of them take (robot id, Zenoh
endpoints, calibrations, ports) and their checks, the progress bar and the stop on Ctrl-C; the child
processes ``pneuma up``, ``pneuma demo`` and ``pneuma replay --console`` start are in
:mod:`pneuma.robot.cli.stack`.

No subcommand imports another's module; they import this one (and the stack). At module level it
imports only the standard library and ``pneuma.robot.errors``: ``pneuma model`` builds every
subcommand's parser, so product code (``pneuma.server``, ``pneuma.sim``, Zenoh) is imported inside
the functions that use it."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
from pathlib import Path
from typing import Any, TextIO

from pneuma.robot.errors import ParameterError

ENDPOINT_TEXT = "tcp/127.0.0.1:7447"
"""The robot's default Zenoh endpoint as the help texts name it (``pneuma.robot.node.config``'s
DEFAULT_ENDPOINT, which imports Zenoh, is the one the sessions use)."""
CONSOLE_PORT = 8000
"""The console's HTTP port unless told: ``pneuma server``, ``up``, ``demo``, ``replay --console``."""
READY_TIMEOUT_S = 30.0
"""How long a started robot and console have to be ready. Generous: the first start compiles the
plant (numba caches it for the next)."""
CONSOLE_SERVO_TIMEOUT_MS = 100.0
"""The pivot-stream watchdog of the robot started with a console (``pneuma up``, ``pneuma demo``): at
most 100 ms, as issue 12 asks; above the robot's own 50 ms (for a client beside it) because the
stream crosses the console process, which shares the host with the robot and the browsers. It was
500 ms while the robot's watchdogs counted loop ticks, whose length in wall time followed the loop's
lag: a loop catching up after a stall ran up to 50 ticks back to back with no chance for a setpoint
to arrive, a starved one stretched 500 ms to 2.9 s, and no smaller value held on this 2-core host.
The watchdogs run on the monotonic clock (the supervisor): this is wall time. The issue's ten minutes
of console streaming with eight monitor pages open (``pneuma bench soak``) tripped it 174 times on
this host, the pages' software rendering taking the two cores (docs/performance.md). Seen: at a
load average of 9 on this host the stream's setpoints arrived up to 267 ms apart, which trips it
(tests on this shared host raise it, as ``pneuma demo --servo-timeout-ms`` allows). The stream
carries a target (inside the limits, approached at the pivot rate limit), not a velocity: a trip
holds the arm where it is."""


_SAY = threading.Lock()


def freeze_heap() -> None:
    """Before a process starts its real-time work: collect, then move every object built so far
    (modules, compiled kernels, parameters) out of the cyclic collector's view (``gc.freeze``). A
    full collection walks every tracked object: in a started robot process (some 146,000) it took
    77-93 ms here, a stall of the 1 kHz loop longer than the servo watchdog allows; after the freeze
    it walks only what was made since (under 0.1 ms)."""
    import gc

    gc.collect()
    gc.freeze()


def say(text: str, stream: TextIO | None = None) -> None:
    """``text`` and its newline in one write, flushed: with Python unbuffered (``-u``,
    ``PYTHONUNBUFFERED``) ``print`` writes the two apart, and a line another thread prints to the
    other stream of the same pipe lands between them (a URL a script reads then runs on)."""
    out = sys.stdout if stream is None else stream
    with _SAY:
        out.write(text + "\n")
        out.flush()


# ------------------------------------------------------------------------------------- options


def finite_float(text: str) -> float:
    """An argparse type: a float that is neither NaN nor infinite; a usage error otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def add_zenoh_config_option(p: argparse.ArgumentParser, help: str | None = None) -> None:
    """``--zenoh-config FILE``: a Zenoh config file in place of the built-in session settings."""
    p.add_argument(
        "--zenoh-config", type=Path, help=help or "a Zenoh config file (routers, other machines, TLS)"
    )


def add_listen_option(p: argparse.ArgumentParser, default_note: str = "loopback only") -> None:
    """``--listen ENDPOINT``: where a process that serves a robot's keys listens."""
    p.add_argument(
        "--listen", metavar="ENDPOINT", help=f"listen endpoint (default {ENDPOINT_TEXT}, {default_note})"
    )


def add_connect_option(
    p: argparse.ArgumentParser, help: str, *, repeatable: bool = False, default: str | None = None
) -> None:
    """``--connect ENDPOINT``: the robot (or a router) a process connects to; ``repeatable`` appends."""
    if repeatable:
        p.add_argument("--connect", action="append", metavar="ENDPOINT", help=help)
    else:
        p.add_argument("--connect", metavar="ENDPOINT", default=default, help=help)


def add_network_options(p: argparse.ArgumentParser, role: str) -> None:
    """``--router ENDPOINT``, ``--certs DIR``, ``--role ROLE``: join through a router (``pneuma router``)
    instead of the loopback default, over mutual TLS with ``role``'s certificate (``pneuma certs``)."""
    p.add_argument(
        "--router",
        metavar="ENDPOINT",
        help="join through the Zenoh router at ENDPOINT (pneuma router), as a Zenoh client of it",
    )
    p.add_argument(
        "--certs",
        type=Path,
        metavar="DIR",
        help="mutual TLS with the certificates `pneuma certs` made in DIR: its ca.pem and the role's "
        "ROLE.pem and ROLE.key; tcp/ endpoints become tls/",
    )
    p.add_argument("--role", help=f"the certificate to use from --certs (default {role})")


def network(args: argparse.Namespace, role: str) -> tuple[str | None, Any]:
    """``--router`` and the role's certificate files from ``--certs`` (``args.role`` or ``role``), or
    None; a ParameterError naming what is missing."""
    from pneuma.robot.node.certs import CertError, role_files

    router, certs, given = (
        getattr(args, "router", None),
        getattr(args, "certs", None),
        getattr(args, "role", None),
    )
    if certs is None:
        if given:
            raise ParameterError("--role picks a certificate from --certs DIR: give --certs too")
        return router, None
    if not certs.is_dir():
        raise ParameterError(f"--certs {certs}: no such directory (make one with `pneuma certs --out DIR`)")
    try:
        return router, role_files(certs, given or role)
    except CertError as exc:
        raise ParameterError(str(exc)) from None


def network_argv(args: argparse.Namespace, role: str | None = None) -> list[str]:
    """``--router``, ``--certs`` (and ``--role``) again, for a child process (``pneuma up``)."""
    out = ["--router", args.router] if getattr(args, "router", None) else []
    if getattr(args, "certs", None) is not None:
        out += ["--certs", str(args.certs.resolve()), *(["--role", role] if role else [])]
    return out


def add_calibration_option(p: argparse.ArgumentParser) -> None:
    """``--calibration FILE`` (repeatable), as ``pneuma robot`` and ``pneuma up`` take it."""
    p.add_argument(
        "--calibration",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="a calibration from `pneuma calibrate` (forceps friction, yaw inertia) the robot's "
        "controllers load in place of the seeds' tables (repeatable, one per kind)",
    )


def add_tls_options(p: argparse.ArgumentParser) -> None:
    """``--tls``, ``--cert FILE``, ``--key FILE``: the console over HTTPS and WSS (``pneuma server``,
    ``pneuma up``; read by ``pneuma.server.tls.from_args``)."""
    p.add_argument(
        "--tls",
        action="store_true",
        help="serve HTTPS and WSS: with --cert/--key, or a self-signed certificate made under "
        "PNEUMA_HOME/tls (browsers warn until told to trust it)",
    )
    p.add_argument("--cert", type=Path, metavar="FILE", help="the certificate (PEM) --tls serves")
    p.add_argument("--key", type=Path, metavar="FILE", help="the certificate's private key (PEM)")


# -------------------------------------------------------------------------------------- checks
def check_id(robot_id: str) -> str:
    """A robot id as the keys need it (letters, digits, '_', '-'); a ParameterError saying so if not."""
    from pneuma.robot.protocol import check_robot_id

    try:
        return check_robot_id(robot_id)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None


def check_port(port: int, flag: str = "--port") -> int:
    if not 1 <= port <= 65535:
        raise ParameterError(f"{flag} {port} outside [1, 65535]")
    return port


def check_zenoh_config(path: Path | None) -> None:
    if path is not None and not path.is_file():
        raise ParameterError(f"--zenoh-config {path}: no such file")


def endpoint_host_port(endpoint: str) -> tuple[str, int] | None:
    """``tcp/HOST:PORT`` (or udp) as (HOST, PORT); None for anything else."""
    try:
        proto, rest = endpoint.split("/", 1)
        host, port = rest.rsplit(":", 1)
        return (host, int(port)) if proto in ("tcp", "udp") else None
    except ValueError:
        return None


def load_calibrations(paths: list[Path]) -> dict[str, Any]:
    """Each ``--calibration`` file by its kind; a bad file, or two of one kind, is refused."""
    from pneuma.robot.control.calibration import calibration_kind, load_calibration

    out: dict[str, Any] = {}
    first: dict[str, Path] = {}
    for path in paths:
        try:
            cal = load_calibration(path)
        except ValueError as exc:
            raise ParameterError(f"--calibration {exc}") from None
        kind = calibration_kind(cal)
        if kind in first:
            raise ParameterError(
                f"--calibration {path}: a second {kind.replace('_', ' ')} calibration "
                f"(the first: {first[kind]}); give one"
            )
        first[kind] = path
        out[str(path)] = cal
    return out


# ------------------------------------------------------------------------------ Zenoh sessions
def listen_where(
    listen: str | None, zenoh_config: Path | None, router: str | None = None, tls: Any = None
) -> str:
    """Where a listening session is (or the router it joins), as a ready line says it."""
    where = listen or (ENDPOINT_TEXT if zenoh_config is None else str(zenoh_config))
    where = f"router {router}" if router else where
    return where if tls is None else f"{where}, tls as {tls.role}"


def open_listening(
    zenoh_config: Path | None, listen: str | None, router: str | None = None, tls: Any = None
) -> Any:
    """A Zenoh session listening on ``listen`` (or as the config file says), as the robot's; through
    ``router`` instead, if given; over mutual TLS with ``tls`` (``pneuma.robot.node.certs.RoleFiles``)."""
    import zenoh
    from pneuma.robot.node.config import robot_config

    check_zenoh_config(zenoh_config)
    if router and listen:
        raise ParameterError(f"--router {router} and --listen {listen}: through a router it listens nowhere")
    try:
        return zenoh.open(robot_config(zenoh_config, listen, router, tls))
    except (zenoh.ZError, ValueError) as exc:
        where = listen_where(listen, zenoh_config, router, tls)
        raise ParameterError(f"cannot open the Zenoh session on {where}: {exc}") from None


def open_connected(
    connect: str | None,
    zenoh_config: Path | None,
    timestamped: bool = False,
    router: str | None = None,
    tls: Any = None,
) -> Any:
    """A Zenoh session connected to ``connect`` (default the robot's endpoint), or through
    ``router``, or as the config file says; ``tls`` as in :func:`open_listening`; ``timestamped``
    turns Zenoh's timestamps on (a recorder's)."""
    import zenoh
    from pneuma.robot.node.config import DEFAULT_ENDPOINT, client_config

    check_zenoh_config(zenoh_config)
    endpoint = connect or DEFAULT_ENDPOINT
    try:
        config = client_config(endpoint, zenoh_config, router, tls)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if timestamped:
        from pneuma.robot.recording.writer import timestamping

        config = timestamping(config)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        where = f"router {router}" if router else endpoint
        raise ParameterError(f"cannot open a Zenoh session to {where}: {exc}") from None


# ----------------------------------------------------------------------------- running, stopping
_STOP: threading.Event | None = None
"""The event of :func:`stop_on_signals` in this process, once installed."""


def stop_on_signals() -> threading.Event:
    """An event Ctrl-C (SIGINT) and SIGTERM set: a long-running subcommand waits on it, then cleans
    up. While it starts its children, the waits for them give up at once (KeyboardInterrupt: what
    was started is stopped)."""
    global _STOP
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    _STOP = stop
    return stop


def check_stop() -> None:
    """KeyboardInterrupt once :func:`stop_on_signals`' event is set (a wait that gives up)."""
    if _STOP is not None and _STOP.is_set():
        raise KeyboardInterrupt


class ProgressBar:
    """A progress bar on stderr, ``bar(fraction)``: redrawn in place on a terminal, every 10 % in a log."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.last = -1
        self.tty = sys.stderr.isatty()

    def __call__(self, fraction: float) -> None:
        pct = int(fraction * 100)
        if pct == self.last or (not self.tty and pct % 10 and pct != 100):
            return
        self.last = pct
        bar = "#" * (pct // 4) + "." * (25 - pct // 4)
        end = "\r" if self.tty and pct < 100 else "\n"
        print(f"{self.name} [{bar}] {pct:3d}%", end=end, file=sys.stderr, flush=True)
