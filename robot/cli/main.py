"""The ``pneuma`` command: one entry point, one module per subcommand (imported on demand)."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from pneuma.robot.errors import PneumaError

# name -> (module, one-line help). Each module defines add_arguments(parser) and run(args) -> int.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "model": ("pneuma.robot.cli.model_cmd", "print the kinematic model and every parameter"),
    "ik": ("pneuma.robot.cli.ik_cmd", "solve the arm for a pivot pose about an RCM"),
    "experiment": ("pneuma.robot.cli.experiment_cmd", "run one of the seeds' experiments in simulation"),
    "calibrate": (
        "pneuma.robot.cli.calibrate_cmd",
        "run a calibration on the simulated instrument and save it",
    ),
    "robot": ("pneuma.robot.cli.robot_cmd", "run the robot process (controllers, safety, Zenoh)"),
    "sim-device": ("pneuma.robot.cli.sim_device_cmd", "run the simulated plant as an IO board on Zenoh"),
    "bench": ("pneuma.robot.cli.bench_cmd", "run a benchmark (sim: the plant's speed and accuracy)"),
    "server": ("pneuma.robot.cli.server_cmd", "run the console: viser scene and HTTP API for every robot"),
    "up": ("pneuma.robot.cli.up_cmd", "start a simulated robot and the console, and print their URLs"),
    "token": ("pneuma.robot.cli.token_cmd", "make, list or revoke a console access token"),
    "record": ("pneuma.robot.cli.record_cmd", "record everything a robot publishes into an MCAP file"),
    "replay": ("pneuma.robot.cli.replay_cmd", "play a recording back on Zenoh as if it were the robot"),
    "report": ("pneuma.robot.cli.report_cmd", "write a self-contained HTML report of a recording"),
    "demo": ("pneuma.robot.cli.demo_cmd", "run a scripted demo session (against a console, or its own)"),
    "router": ("pneuma.robot.cli.router_cmd", "run a Zenoh router with the project's access control"),
    "certs": ("pneuma.robot.cli.certs_cmd", "make a CA and one certificate per role for mutual TLS"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pneuma",
        description="Teleoperation console and control stack for a pneumatically driven surgical robot.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        importlib.import_module(module).add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(importlib.import_module(args._module).run(args))
    except PneumaError as exc:
        print(f"pneuma {args.command}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `pneuma model | head`: the reader left, nothing to report
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
