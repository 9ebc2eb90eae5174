"""The simulated endoscope of one robot, and each page's camera.

The endoscope has no image port: it is a pose in ``base`` (the default beside the RCM, following it
until an operator sets one: robot/model/camera_frame.py), drawn in every page's scene as a camera
frustum. A page's **Camera** buttons choose what its viser camera (the per-client camera) shows:

- ``Free``: the page's own orbit, from the overview framing the arm (:func:`overview_camera`);
- ``Endoscope``: the page's camera is put at the endoscope's pose and kept there (moved back within
  a tick when dragged away). On an operator's page the arrow keys, the gamepad and the dragged target
  then act in the camera's frame (:meth:`Endoscope.frame_for`, used by the page's ``nudge`` and
  ``rate`` routes; the target's handles turn to the picture's right, up and in);
- ``Follow operator`` (monitors): the page's camera is put where the operator's page's camera is
  (the lease holder's newest operator page, else the newest one).

Setting the pose (``PUT /api/robots/{id}/endoscope``, or the operator panel's Endoscope pose folder)
needs the operator role and, when someone holds the robot's lease, that it is the caller's: the scope
changes the frame the holder drives in. It moves no robot.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import viser
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.model import arm as arm_model
from pneuma.robot.model.camera_frame import WORLD_UP, CameraPose, default_endoscope, endoscope_violations
from pneuma.robot.model.params import NOMINAL
from pneuma.robot.model.params.endoscope import ENDOSCOPE, EndoscopeParams
from pneuma.robot.model.rotations import Mat3, quat_wxyz
from pneuma.server.access.lease import Via
from pneuma.server.access.tokens import Identity
from pneuma.server.bridge import RobotLink
from pneuma.server.console import ConflictError, Console, ForbiddenError, InvalidError
from pneuma.server.fixed_text import FixedText

TICK_HZ = 10.0
"""How often each page's camera is checked against what its mode wants (and put back)."""
POSITION_TOL_M = 5e-4
FOV_TOL_RAD = 1e-3
FRUSTUM_COLOR = (0, 140, 130)
FRUSTUM_ASPECT = 16 / 9
"""A laparoscope's picture (HD)."""
FRUSTUM_SCALE_M = 0.03
"""The frustum drawn 30 mm deep: the scope's size against the instrument."""
OVERVIEW_DIRECTION = (0.95, -0.45, 0.5)
"""The overview looks at the arm from its side, behind the trocar and above (base)."""
OVERVIEW_FOV_RAD = 75.0 * math.pi / 180.0
"""viser's default vertical field of view, the one new pages open with."""
OVERVIEW_PANEL_SHIFT = 0.35
"""The arm drawn left of the middle by this share of the half-width: the panel covers the right."""


class CameraMode(StrEnum):
    FREE = "Free"
    ENDOSCOPE = "Endoscope"
    FOLLOW = "Follow operator"


@dataclass
class _Page:
    client: viser.ClientHandle
    who: Identity
    operator: bool
    opened_s: float
    frustum: Any
    target: Any
    line: FixedText
    mode: CameraMode = CameraMode.FREE
    drawn_version: int = -1


@dataclass(frozen=True)
class _View:
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov_rad: float


def overview_camera(arm_q_rad: tuple[float, ...] = NOMINAL.pivot.nominal_joints_rad) -> tuple[Any, Any]:
    """(position, look_at) of a new page's camera: the arm at its nominal pose (shoulder, elbow,
    wrist, tip and the default RCM) inside viser's default field of view, from its side and above,
    drawn left of the middle so the panel on the right does not cover it."""
    pose = arm_model.forward(arm_q_rad)
    pts = np.array([np.zeros(3), pose.p_base_elbow, pose.p_base_wrist, pose.p_base_tip])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(np.max(np.linalg.norm(pts - centre, axis=1))) + 0.08  # the links' own size
    back = np.array(OVERVIEW_DIRECTION) / np.linalg.norm(OVERVIEW_DIRECTION)
    distance = radius / math.sin(OVERVIEW_FOV_RAD / 2)
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    look_at = centre + OVERVIEW_PANEL_SHIFT * distance * math.tan(OVERVIEW_FOV_RAD / 2) * right
    position = look_at + distance * back
    return tuple(float(x) for x in position), tuple(float(x) for x in look_at)


class Endoscope:
    """The robot's simulated endoscope and the cameras of the pages that look through it."""

    def __init__(self, console: Console, link: RobotLink, params: EndoscopeParams = ENDOSCOPE) -> None:
        self.console = console
        self.link = link
        self.params = params
        self._set: CameraPose | None = None
        self._set_by: str | None = None
        self._version = 0
        self._drawn: CameraPose | None = None
        self._pages: dict[int, _Page] = {}
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"pneuma-endoscope-{link.id}", daemon=True)
        console.input_frames[link.id] = self.frame_for

    # ---------------------------------------------------------------------------------- pose
    def rcm(self) -> np.ndarray:
        """The registered RCM, else the robot's default one."""
        r = self.link.latest(P.RCM_MEASURED_CP, P.RcmState)
        if r is not None and r.position is not None:
            return np.array(r.position)
        info = self.link.info
        return np.array(info.default_rcm_m if info is not None else [0.0, 0.7, -0.1])

    def pose(self) -> CameraPose:
        with self._lock:
            return self._set if self._set is not None else default_endoscope(self.rcm(), self.params)

    def state(self) -> P.EndoscopeState:
        pose, rcm = self.pose(), self.rcm()
        return P.EndoscopeState(
            position_m=list(pose.position_m),
            look_at_m=list(pose.look_at_m),
            fov_rad=pose.fov_rad,
            direction=[float(x) for x in pose.direction],
            default=self._set is None,
            rcm_m=[float(x) for x in rcm],
            set_by=self._set_by,
        )

    def _may_set(self, who: Identity, what: str, via: Via, body: Any) -> None:
        rid = self.link.id
        if not who.can_command:
            self.console.audit.append(who.name, rid, what, False, "monitor role", payload=body, via=via)
            raise ForbiddenError(f"{who.name} is a monitor: monitors may watch but not move the endoscope")
        lease = self.console.leases.holder(rid)
        if lease is not None and lease.holder != who.name:
            why = (
                f"{lease.holder} holds control of {rid}, and drives in the endoscope's frame: take over first"
            )
            self.console.audit.append(who.name, rid, what, False, why, payload=body, via=via)
            raise ConflictError(why)

    def set_pose(self, who: Identity, body: P.EndoscopePose, via: Via) -> P.EndoscopeState:
        """Put the endoscope at ``body`` (checked: 422 with the valid ranges), audited."""
        payload = body.model_dump()
        self._may_set(who, "endoscope", via, payload)
        p, a = body.position_m, body.look_at_m
        fov = self.params.default_fov_rad if body.fov_rad is None else body.fov_rad
        pose = CameraPose((p[0], p[1], p[2]), (a[0], a[1], a[2]), fov)
        bad = endoscope_violations(pose, self.rcm(), self.params)
        if bad:
            why = "endoscope pose refused: " + "; ".join(bad)
            self.console.audit.append(
                who.name, self.link.id, "endoscope", False, why, payload=payload, via=via
            )
            raise InvalidError(why)
        with self._lock:
            self._set, self._set_by = pose, who.name
            self._version += 1
        self.console.audit.append(who.name, self.link.id, "endoscope", True, payload=payload, via=via)
        self.tick()
        return self.state()

    def reset(self, who: Identity, via: Via) -> P.EndoscopeState:
        """Back to the default pose beside the RCM."""
        self._may_set(who, "endoscope default", via, None)
        with self._lock:
            self._set, self._set_by = None, None
            self._version += 1
        self.console.audit.append(who.name, self.link.id, "endoscope default", True, via=via)
        self.tick()
        return self.state()

    def frame_for(self, who: str) -> Mat3 | None:
        """R_base_cam of the endoscope while one of ``who``'s operator pages looks through it (their
        keys and pad then act in its picture), else None (the base frame's pivot)."""
        with self._lock:
            looking = any(
                p.operator and p.who.name == who and p.mode == CameraMode.ENDOSCOPE
                for p in self._pages.values()
            )
        return self.pose().R_base_cam if looking else None

    # --------------------------------------------------------------------------------- pages
    def page_opened(
        self, client: viser.ClientHandle, who: Identity, operator: bool, target: Any = None
    ) -> None:
        """A page's Camera buttons and its frustum of the scope; ``target``: the operator panel's
        draggable pivot target, turned to the camera's axes while the page looks through the scope."""
        g = client.gui
        modes = [CameraMode.FREE, CameraMode.ENDOSCOPE] + ([] if operator else [CameraMode.FOLLOW])
        pose = self.pose()
        with g.add_folder("View", order=15 if operator else 6):
            buttons = g.add_button_group("Camera", [m.value for m in modes])
            line = FixedText(g, 1)
        frustum = client.scene.add_camera_frustum(
            "/pneuma/endoscope",
            fov=pose.fov_rad,
            aspect=FRUSTUM_ASPECT,
            scale=FRUSTUM_SCALE_M,
            thickness=2.0,
            thickness_units="screen",
            color=FRUSTUM_COLOR,
        )
        page = _Page(client, who, operator, time.monotonic(), frustum, target, line)
        with self._lock:
            self._pages[client.client_id] = page
        self._show_mode(page)
        if operator:
            self._pose_controls(client, who)

        @buttons.on_click
        def _(_: Any) -> None:
            self.set_mode(client.client_id, CameraMode(buttons.value))

    def page_closed(self, client_id: int) -> None:
        with self._lock:
            self._pages.pop(client_id, None)

    def set_mode(self, client_id: int, mode: CameraMode) -> None:
        with self._lock:
            page = self._pages.get(client_id)
            if page is None:
                return
            back = page.mode != CameraMode.FREE and mode == CameraMode.FREE
            page.mode = mode
            page.drawn_version = -1
        self._show_mode(page)
        if back:  # the free orbit starts again from the overview, not inside the scope
            position, look_at = overview_camera()
            _put(
                page.client,
                _View(np.array(position), np.array(look_at), np.array(WORLD_UP), OVERVIEW_FOV_RAD),
            )
        self.tick()

    def _show_mode(self, page: _Page) -> None:
        text = {
            CameraMode.FREE: "camera: free (drag to orbit)",
            CameraMode.ENDOSCOPE: "camera: the endoscope"
            + (" · keys, pad and target act in its picture" if page.operator else ""),
            CameraMode.FOLLOW: "camera: following the operator's view",
        }[page.mode]
        page.line.set(text)

    def _pose_controls(self, client: viser.ClientHandle, who: Identity) -> None:
        """The operator panel's Endoscope pose folder: position and look-at (mm, base), field (deg)."""
        g = client.gui
        pose = self.pose()
        with g.add_folder("Endoscope pose", order=16, expand_by_default=False):
            pos = g.add_vector3("Scope at (mm)", tuple(round(1e3 * x, 1) for x in pose.position_m), step=1.0)
            at = g.add_vector3("Looks at (mm)", tuple(round(1e3 * x, 1) for x in pose.look_at_m), step=1.0)
            fov = g.add_number("Field (deg)", round(math.degrees(pose.fov_rad), 1), step=1.0)
            apply = g.add_button("Set endoscope pose")
            default = g.add_button("Default endoscope pose")

        def refused(what: str, exc: Exception) -> None:
            detail = getattr(exc, "detail", str(exc))
            client.add_notification(
                title=f"{what}: refused", body=detail, color="red", auto_close_seconds=8.0
            )

        def show(state: P.EndoscopeState) -> None:
            pos.value = tuple(round(1e3 * x, 1) for x in state.position_m)  # type: ignore[misc]
            at.value = tuple(round(1e3 * x, 1) for x in state.look_at_m)  # type: ignore[misc]
            fov.value = round(math.degrees(state.fov_rad), 1)  # type: ignore[misc]

        @apply.on_click
        def _(_: Any) -> None:
            body = P.EndoscopePose(
                position_m=[x / 1e3 for x in pos.value],
                look_at_m=[x / 1e3 for x in at.value],
                fov_rad=math.radians(float(fov.value)),
            )
            try:
                show(self.set_pose(who, body, "browser"))
            except (ConflictError, ForbiddenError, InvalidError) as exc:
                refused("endoscope", exc)

        @default.on_click
        def _(_: Any) -> None:
            try:
                show(self.reset(who, "browser"))
            except (ConflictError, ForbiddenError) as exc:
                refused("endoscope", exc)

    # ---------------------------------------------------------------------------------- tick
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self.console.input_frames.get(self.link.id) == self.frame_for:
            self.console.input_frames.pop(self.link.id, None)

    def _run(self) -> None:
        while not self._stop.wait(1.0 / TICK_HZ):
            if not self._pages:  # no page: nothing to put anywhere (the scene idles too)
                continue
            try:
                self.tick()
            except Exception as exc:  # a closing page must not end the others' cameras
                print(f"pneuma server: endoscope {self.link.id}: {exc!r}", flush=True)

    def _leader(self) -> _Page | None:
        """The page monitors follow: the lease holder's newest operator page, else the newest."""
        lease = self.console.leases.holder(self.link.id)
        ops = sorted((p for p in self._pages.values() if p.operator), key=lambda p: p.opened_s)
        mine = [p for p in ops if lease is not None and p.who.name == lease.holder]
        chosen = mine or ops
        return chosen[-1] if chosen else None

    def tick(self) -> None:
        """Each page's camera where its mode wants it, its frustum on the scope's pose (hidden while
        the page looks through it), its target's axes on the camera's."""
        pose = self.pose()
        with self._lock:
            pages = list(self._pages.values())
            leader = self._leader()
            version = self._version
            moved = self._drawn is None or self._drawn != pose
            self._drawn = pose
        scope = _View(
            np.array(pose.position_m), np.array(pose.look_at_m), np.array([0.0, 0.0, 1.0]), pose.fov_rad
        )
        lead = None if leader is None else _read(leader.client)
        R = pose.R_base_cam
        for page in pages:
            want: _View | None = None
            through = page.mode == CameraMode.ENDOSCOPE
            if through:
                want = scope
            elif page.mode == CameraMode.FOLLOW and leader is not None:
                want = lead
                through = leader.mode == CameraMode.ENDOSCOPE
            if want is not None:
                _put(page.client, want)
            if moved or page.drawn_version != version:
                page.frustum.position = tuple(pose.position_m)
                page.frustum.wxyz = tuple(quat_wxyz(R))
                page.frustum.fov = pose.fov_rad
                page.drawn_version = version
            page.frustum.visible = not through
            if page.target is not None:
                wxyz = quat_wxyz(R) if page.mode == CameraMode.ENDOSCOPE else np.array([1.0, 0.0, 0.0, 0.0])
                page.target.wxyz = tuple(float(x) for x in wxyz)


def _read(client: viser.ClientHandle) -> _View | None:
    """A page's camera as the page last reported it (None before its first report)."""
    try:
        cam = client.camera
        return _View(
            np.array(cam.position), np.array(cam.look_at), np.array(cam.up_direction), float(cam.fov)
        )
    except AssertionError:  # viser: no camera message from the page yet
        return None


def _put(client: viser.ClientHandle, want: _View) -> None:
    """Move a page's camera to ``want`` unless it is there already (within half a millimetre)."""
    now = _read(client)
    if now is None:
        return
    near = (
        np.allclose(now.position, want.position, atol=POSITION_TOL_M)
        and np.allclose(now.look_at, want.look_at, atol=POSITION_TOL_M)
        and np.allclose(now.up / np.linalg.norm(now.up), want.up / np.linalg.norm(want.up), atol=1e-3)
        and abs(now.fov_rad - want.fov_rad) < FOV_TOL_RAD
    )
    if near:
        return
    cam = client.camera
    with client.atomic():
        cam.position = want.position
        cam.look_at = want.look_at
        cam.up_direction = want.up
        cam.fov = want.fov_rad
