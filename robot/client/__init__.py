"""The Python client: a robot through a console's HTTP API, or straight over Zenoh.

from pneuma.robot.client import connect
with connect("http://127.0.0.1:8000", token=TOKEN) as arm:   # or connect(zenoh="tcp/127.0.0.1:7447"),
                                                            # or connect(router=EP, certs=DIR, name=NAME)
    arm.take_control()
    arm.enable()
    arm.home()
    arm.register_rcm()
    arm.set_mode("pivot")
    arm.move_pivot(0.2, 0.0, 0.10, duration_s=2.0)
"""

from __future__ import annotations

from pathlib import Path

from pneuma.robot.client.base import (
    AccessError,
    ClientError,
    Robot,
    RobotRefusedError,
    StaleStateError,
    WaitTimeoutError,
)

__all__ = [
    "AccessError",
    "ClientError",
    "Robot",
    "RobotRefusedError",
    "StaleStateError",
    "WaitTimeoutError",
    "connect",
]


def connect(
    url: str | None = None,
    token: str | None = None,
    robot_id: str = "arm1",
    zenoh: str | None = None,
    name: str = "script",
    credential: Path | str | None = None,
    router: str | None = None,
    certs: Path | str | None = None,
) -> Robot:
    """A console at ``url`` (with its ``token``), or, with ``zenoh=ENDPOINT``, the robot directly,
    commanding it with its commander ``credential`` (default: the file ``pneuma robot`` keeps under
    ``PNEUMA_HOME``); or the robot through ``router=ENDPOINT`` (``pneuma router``), over mutual TLS
    with ``certs``' ``script-<name>`` certificate if given (``pneuma certs --script NAME``)."""
    if url is not None:
        if token is None:
            raise ClientError("a console needs a token (pneuma token --role operator)")
        from pneuma.robot.client.http_client import ConsoleRobot

        return ConsoleRobot(url, token, robot_id)
    from pneuma.robot.client.zenoh_client import ZenohRobot

    path = None if credential is None else Path(credential)
    cert_dir = None if certs is None else Path(certs)
    return ZenohRobot(
        robot_id, zenoh or "tcp/127.0.0.1:7447", name, credential=path, router=router, certs=cert_dir
    )
