"""A queryable's answer ends at once, whatever its handler keeps: real Zenoh sessions on loopback.
A handler that kept the query (here: in a list; in the robot, a reference cycle the garbage
collector had not reached yet) left its caller waiting out the query's timeout, then a ``Timeout``
error after the reply."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator

import pytest
import zenoh
from pneuma.robot.node.config import client_config, robot_config
from pneuma.robot.node.queries import answering

KEY = "pneuma/test/cmd/x"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def sessions() -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    server = zenoh.open(robot_config(listen=endpoint))
    caller = zenoh.open(client_config(endpoint))
    try:
        yield server, caller
    finally:
        caller.close()
        server.close()


def _ask(caller: zenoh.Session, timeout_s: float) -> tuple[list[zenoh.Reply], float]:
    t0 = time.monotonic()
    replies = list(caller.get(KEY, timeout=timeout_s))
    return replies, time.monotonic() - t0


def test_an_answer_ends_at_once_though_the_handler_keeps_the_query(
    sessions: tuple[zenoh.Session, zenoh.Session],
) -> None:
    server, caller = sessions
    kept: list[zenoh.Query] = []

    def refuse(query: zenoh.Query) -> None:
        kept.append(query)  # outlives the handler
        query.reply_err(b"refused: why")

    decl = server.declare_queryable(KEY, answering(refuse))
    time.sleep(0.3)  # the declaration reaches the caller
    replies, took = _ask(caller, 5.0)
    decl.undeclare()
    assert [r.err.payload.to_bytes() for r in replies if r.err is not None] == [b"refused: why"]
    assert len(replies) == 1, "no Timeout after the reply"
    assert took < 2.0, took
