"""Queryables that always end their answer.

A Zenoh query ends with a final message sent when the query object is finalized; in Python that is
when ``Query.drop()`` runs (or its ``with`` block ends), not reliably when the last reference goes.
A handler that replied but left the query to the garbage collector had its caller wait out the
query's whole timeout and get a ``Timeout`` error after the reply (seen on a loaded host: a refused
command, then ``Timeout`` 10 s later). Every queryable of the robot and the replay is declared
through :func:`answering`.
"""

from __future__ import annotations

from collections.abc import Callable

import zenoh


def answering(handler: Callable[[zenoh.Query], None]) -> Callable[[zenoh.Query], None]:
    """``handler`` run inside the query's ``with`` block: its replies, then the final message, at
    once, whatever the handler did (returned, refused, raised)."""

    def answer(query: zenoh.Query) -> None:
        with query:
            handler(query)

    return answer
