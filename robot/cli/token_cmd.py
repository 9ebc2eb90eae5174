"""``pneuma token``: make (or list, or revoke) an access token for the console."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--role", choices=["operator", "monitor"], help="operator: may command; monitor: may watch"
    )
    p.add_argument("--name", help="who the token is for, as the audit log and the lease show it")
    p.add_argument("--list", action="store_true", help="list the tokens (names and roles, never the tokens)")
    p.add_argument("--revoke", metavar="NAME", help="revoke the token of this name")


def run(args: argparse.Namespace) -> int:
    from pneuma.robot.errors import ParameterError
    from pneuma.server.access.tokens import TokenStore
    from pneuma.server.home import tokens_path

    store = TokenStore(tokens_path())
    if args.list:
        for e in store.list():
            print(f"{e['name']}\t{e['role']}\t{e.get('created', '')}")
        return 0
    if args.revoke:
        if not store.revoke(args.revoke):
            raise ParameterError(f"no token named {args.revoke!r} (pneuma token --list shows them)")
        print(f"revoked {args.revoke}")
        return 0
    if args.role is None:
        raise ParameterError("give --role operator or --role monitor (or --list, --revoke NAME)")
    print(store.create(args.role, args.name))
    return 0
