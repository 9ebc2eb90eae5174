"""Each page's camera in server/endoscope.py, in process, with stand-in pages (a camera, a frustum, the
draggable target): a page in the endoscope view is put at the scope's pose and kept there, a monitor
following the operator is put where the operator's page looks, a page looking through the scope does
not draw its frustum, and the operator's inputs act in the scope's frame only while they look."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.rotations import quat_wxyz
from pneuma.server.access.tokens import Identity, Role
from pneuma.server.endoscope import CameraMode, Endoscope, _Page, overview_camera

RCM = [float(x) for x in pv.default_rcm()]


class Camera:
    """viser's per-client camera as the server side sees it (reported by the page)."""

    def __init__(self, position: tuple[float, ...], look_at: tuple[float, ...]) -> None:
        self.position = np.array(position)
        self.look_at = np.array(look_at)
        self.up_direction = np.array([0.0, 0.0, 1.0])
        self.fov = math.radians(75)


class Client:
    def __init__(self, client_id: int, camera: Camera) -> None:
        self.client_id = client_id
        self.camera = camera

    @contextlib.contextmanager
    def atomic(self) -> Iterator[None]:
        yield


class Line:
    def set(self, *rows: str) -> None:
        self.text = rows


class Link:
    id = "arm1"
    info = SimpleNamespace(default_rcm_m=RCM)

    def latest(self, key: str, cls: type) -> Any:
        return P.RcmState(seq=0, stamp=0.0, position=RCM) if key == P.RCM_MEASURED_CP else None


class Console:
    def __init__(self, holder: str | None) -> None:
        self.input_frames: dict[str, Any] = {}
        self.leases = SimpleNamespace(
            holder=lambda rid: None if holder is None else SimpleNamespace(holder=holder)
        )


def page(scope: Endoscope, cid: int, who: str, operator: bool, opened_s: float) -> _Page:
    p = _Page(
        Client(cid, Camera((1.0, 0.0, 0.4), (0.0, 0.5, -0.1))),  # type: ignore[arg-type]
        Identity(who, Role.OPERATOR if operator else Role.MONITOR),
        operator,
        opened_s,
        SimpleNamespace(visible=True),
        SimpleNamespace(wxyz=(1.0, 0.0, 0.0, 0.0)) if operator else None,
        Line(),  # type: ignore[arg-type]
    )
    scope._pages[cid] = p
    return p


@pytest.fixture
def scope() -> Endoscope:
    return Endoscope(Console(holder="alice"), Link())  # type: ignore[arg-type]


def test_the_endoscope_view_is_put_at_the_scope_and_kept_there(scope: Endoscope) -> None:
    op = page(scope, 1, "alice", True, 0.0)
    scope.tick()
    assert op.client.camera.position.tolist() == [1.0, 0.0, 0.4]  # free: the page's own orbit
    assert op.frustum.visible and scope.frame_for("alice") is None
    scope.set_mode(1, CameraMode.ENDOSCOPE)
    pose = scope.pose()
    np.testing.assert_allclose(op.client.camera.position, pose.position_m)
    np.testing.assert_allclose(op.client.camera.look_at, pose.look_at_m)
    assert op.client.camera.fov == pose.fov_rad and not op.frustum.visible
    np.testing.assert_allclose(op.target.wxyz, quat_wxyz(pose.R_base_cam))  # the target's axes: the picture's
    np.testing.assert_allclose(scope.console.input_frames["arm1"]("alice"), pose.R_base_cam)
    assert scope.frame_for("bob") is None  # another operator's inputs stay in the base frame
    op.client.camera.position = np.array([0.5, 0.2, 0.3])  # the operator drags the view away
    scope.tick()
    np.testing.assert_allclose(op.client.camera.position, pose.position_m)
    scope.set_mode(1, CameraMode.FREE)  # back to the overview, the page's own orbit from there
    np.testing.assert_allclose(op.client.camera.position, overview_camera()[0])
    assert op.frustum.visible and scope.frame_for("alice") is None and op.target.wxyz == (1.0, 0.0, 0.0, 0.0)


def test_a_monitor_follows_the_lease_holders_view(scope: Endoscope) -> None:
    bob = page(scope, 1, "bob", True, 0.0)
    alice = page(scope, 2, "alice", True, 1.0)
    mon = page(scope, 3, "carol", False, 2.0)
    alice.client.camera.position = np.array([0.7, 0.1, 0.2])
    alice.client.camera.fov = 0.9
    scope.set_mode(3, CameraMode.FOLLOW)
    np.testing.assert_allclose(mon.client.camera.position, [0.7, 0.1, 0.2])  # alice holds the lease
    assert mon.client.camera.fov == 0.9 and mon.frustum.visible
    assert bob.client.camera.position.tolist() == [1.0, 0.0, 0.4]
    scope.set_mode(2, CameraMode.ENDOSCOPE)  # alice looks through the scope: so does the monitor
    scope.tick()
    np.testing.assert_allclose(mon.client.camera.position, scope.pose().position_m)
    assert not mon.frustum.visible
