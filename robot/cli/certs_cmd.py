"""``pneuma certs``: a CA and one certificate per role, for ``pneuma router --certs`` and every
``--certs`` option (``robot/node/certs.py``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pneuma.robot.cli.common import check_id
from pneuma.robot.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="the directory to write (or add to)"
    )
    p.add_argument(
        "--robot",
        action="append",
        default=[],
        metavar="ID",
        help="a robot's certificate, robot-ID (repeatable; default arm1)",
    )
    p.add_argument(
        "--script",
        action="append",
        default=[],
        metavar="NAME",
        help="a script's certificate, script-NAME (repeatable; the Python client's name)",
    )
    p.add_argument(
        "--host",
        action="append",
        default=[],
        metavar="NAME",
        help="a name or address the router is reached by, besides localhost, loopback and this "
        "machine's name (repeatable)",
    )


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.node.certs import CertError, make

    robots = [check_id(r) for r in args.robot or ["arm1"]]
    scripts = [check_id(s) for s in args.script]
    roles = [
        "router",
        "console",
        "monitor",
        *(f"robot-{r}" for r in robots),
        *(f"script-{s}" for s in scripts),
    ]
    try:
        written = make(args.out, roles, args.host)
    except (CertError, ValueError) as exc:
        raise ParameterError(f"--out {args.out}: {exc}") from None
    for path in written:
        print(f"pneuma certs: wrote {path}")
    kept = len(roles) + 1 - len([p for p in written if p.suffix == ".pem"])
    if kept:
        print(f"pneuma certs: kept {kept} certificate(s) already in {args.out}")
    print(
        f"pneuma certs: ready ({args.out}: give each host ca.pem and its own role's .pem and .key; "
        "ca.key signs new ones and stays here)"
    )
    return 0
