"""The endoscope view in a real headless Chromium: the operator page looks through the simulated scope,
and the right arrow key and the gamepad's stick right move the tool tip right in the scope's picture,
with a scope that looks back at the tool from in front of it (where the base frame's right, -yaw, is
the picture's left). The tip is projected with the scope's pose before and after."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest
from conftest import ROBOT, Stack
from playwright.sync_api import BrowserContext, Page, expect
from pneuma.robot.model import camera_frame as cf
from pneuma.robot.model import pivot as pv
from test_browser import API, eventually, open_view
from test_browser import browser as browser  # the module's browser fixture, shared
from test_browser import context as context
from test_browser_gamepad import FAKE_PAD_JS, pivot_ready, pivoting, press, set_pad, target
from test_endoscope_api import off

pytestmark = [pytest.mark.browser, pytest.mark.timeout(400)]

SCOPE = f"{API}/endoscope"


def picture(cam: cf.CameraPose, rcm: np.ndarray, t: list[float]) -> tuple[float, float]:
    """Where the tip of pivot target ``t`` appears in the scope's picture (right, up)."""
    seen = cf.project(cam, pv.tip_pose(rcm, pv.PivotPose.from_array(t))[0])
    assert seen is not None, f"the tip of {t} is behind the scope"
    return seen


def moves_right(cam: cf.CameraPose, rcm: np.ndarray, t0: list[float], t1: list[float]) -> str:
    """'' when the tip moved right in the picture (and hardly up or down), else what it did."""
    (u0, v0), (u1, v1) = picture(cam, rcm, t0), picture(cam, rcm, t1)
    ok = u1 - u0 > 0 and abs(v1 - v0) < 0.25 * (u1 - u0)
    return "" if ok else f"the tip went from ({u0:.4f}, {v0:.4f}) to ({u1:.4f}, {v1:.4f}) in the picture"


def through_a_scope_in_front(context: BrowserContext, s: Stack) -> tuple[Page, np.ndarray, cf.CameraPose]:
    """Alice's operator page (with the fake pad) looking through a scope in front of the tool, which
    looks back at it (the base frame's right, -yaw, is the picture's left): the page, the RCM and the
    scope's pose. The caller puts the default scope back (``DELETE``)."""
    context.add_init_script(FAKE_PAD_JS)
    page: Page = open_view(context, s, "operator", "alice")
    pivot_ready(s)
    rcm = np.array(s.wait_state(lambda v: v["rcm_m"] is not None)["rcm_m"])  # published at ~19 Hz
    front = {"position_m": off(rcm, 0.03, 0.25, 0.05), "look_at_m": off(rcm, 0.0, 0.05, 0.0)}
    r = s.call("PUT", SCOPE, front, who="alice")
    assert r.status == 200, r.body
    cam = cf.CameraPose(tuple(r.body["position_m"]), tuple(r.body["look_at_m"]), r.body["fov_rad"])  # type: ignore[arg-type]
    try:
        page.get_by_role("button", name="Endoscope", exact=True).click()
        expect(page.get_by_text("camera: the endoscope")).to_be_visible()
    except BaseException:
        s.call("DELETE", SCOPE, who="alice")
        raise
    return page, rcm, cam


def test_right_in_the_endoscope_view_is_right_in_its_picture(context: BrowserContext, clean: Stack) -> None:
    s = clean
    page, rcm, cam = through_a_scope_in_front(context, s)
    try:
        # the right arrow key: one nudge (1 deg of the base frame's yaw, read as right in the picture)
        page.bring_to_front()

        def nudged() -> tuple[list[float], list[float]] | None:
            """The target before and after one right arrow (None: the robot's watchdog tripped on
            this loaded host and dropped the target; in pivot mode again, tried anew)."""
            before = pivoting(s)
            with page.expect_response(lambda r: r.url.endswith(f"/robots/{ROBOT}/operator/nudge")) as nudge:
                page.keyboard.press("ArrowRight")
            assert nudge.value.status == 200, nudge.value.text()
            after = nudge.value.json()["console_target"]
            return None if after is None else (before, after)

        t0, t1 = eventually(nudged, lambda: f"a right arrow moves the target: {s.state()}", 30.0)
        why = moves_right(cam, rcm, t0, t1)
        assert not why, f"right arrow: {why}"
        base = pv.tip_pose(rcm, pv.PivotPose.from_array(t0))[0]
        assert (pv.tip_pose(rcm, pv.PivotPose.from_array(t1))[0] - base)[0] < 0  # base -x: not -yaw's +x

        # the gamepad: deadman held, left stick right, until the tip has moved 5 mm
        t0 = pivoting(s)
        tip0 = pv.tip_pose(rcm, pv.PivotPose.from_array(t0))[0]

        def far() -> list[float] | None:
            t = target(s)
            if t is None:  # the robot's watchdog on a loaded host: in pivot mode again, pressed anew
                t0[:] = pivoting(s)
                press(page, (1.0, 0, 0, 0))
                return None
            gone = np.linalg.norm(pv.tip_pose(rcm, pv.PivotPose.from_array(t))[0] - tip0)
            return t if gone > 0.005 else None

        press(page, (1.0, 0, 0, 0))
        t1 = eventually(far, lambda: f"the pad moves the tip 5 mm from {t0}: {target(s)}", 30.0)
        set_pad(page, deadman=False)
        why = moves_right(cam, rcm, t0, t1)
        assert not why, f"stick right: {why}"
        assert t1[3] == pytest.approx(t0[3], abs=1e-9)  # no roll
    finally:
        s.call("DELETE", SCOPE, who="alice")


TOUR = (
    ("right", (1.0, 0.0, 0.0, 0.0), 0, +1),
    ("left", (-1.0, 0.0, 0.0, 0.0), 0, -1),
    ("up", (0.0, -1.0, 0.0, 0.0), 1, -1),
    ("down", (0.0, 1.0, 0.0, 0.0), 1, +1),
    ("in", (0.0, 0.0, 0.0, -1.0), 2, +1),
    ("out", (0.0, 0.0, 0.0, 1.0), 2, -1),
)
"""The pad's sticks in the scope's view: (name, left x, left y, right x, right y), the camera axis the
tip must move along (x right, y down, z into the picture) and which way."""
TOUR_STEP_M = 0.005
ROLL_STEP_RAD = np.radians(5.0)


def in_camera(cam: cf.CameraPose, rcm: np.ndarray, t: list[float]) -> np.ndarray:
    """The tip of pivot target ``t`` in the scope's frame (m: x right, y down, z into the picture)."""
    R = np.asarray(cam.R_base_cam)
    return R.T @ (pv.tip_pose(rcm, pv.PivotPose.from_array(t))[0] - np.asarray(cam.position_m))


def test_the_pivot_tour_with_the_gamepad_in_the_endoscope_view(context: BrowserContext, clean: Stack) -> None:
    """Seed 002's pivot motion done as an operator does it: in the scope's view, with the deadman held,
    each stick direction moves the tip that way in the picture (left stick: right, left, up, down;
    right stick: into and out of the picture) and the right stick's x rolls the tool, nothing else;
    released, it stops."""
    s = clean
    page, rcm, cam = through_a_scope_in_front(context, s)
    try:

        def drive(
            axes: tuple[float, float, float, float], enough: Callable[[list[float], list[float]], bool]
        ) -> tuple[list[float], list[float]]:
            """Deadman held with ``axes`` until ``enough(t0, t)``; released; (t0, t)."""
            t0 = pivoting(s)

            def moved() -> list[float] | None:
                t = target(s)
                if t is None:  # the robot's watchdog on a loaded host: in pivot mode again, pressed anew
                    t0[:] = pivoting(s)
                    press(page, axes)
                    return None
                return t if enough(t0, t) else None

            press(page, axes)
            t1 = eventually(moved, lambda: f"the pad at {axes} moves the target from {t0}: {target(s)}", 30.0)
            set_pad(page, deadman=False)
            return t0, t1

        def far(t0: list[float], t: list[float]) -> bool:
            return bool(np.linalg.norm(in_camera(cam, rcm, t) - in_camera(cam, rcm, t0)) > TOUR_STEP_M)

        for name, axes, axis, sign in TOUR:
            t0, t1 = drive(axes, far)
            d = in_camera(cam, rcm, t1) - in_camera(cam, rcm, t0)
            along = sign * d[axis]
            across = np.delete(d, axis)
            assert along > 0 and np.all(np.abs(across) < 0.35 * along), f"{name}: the tip moved {1e3 * d} mm"
            assert t1[3] == pytest.approx(t0[3], abs=1e-9), f"{name}: the tool rolled"

        t0, t1 = drive((0.0, 0.0, 1.0, 0.0), lambda a, b: abs(b[3] - a[3]) > ROLL_STEP_RAD)
        assert t1[3] > t0[3], f"roll: {t0} -> {t1}"
        tip_moved = np.linalg.norm(in_camera(cam, rcm, t1) - in_camera(cam, rcm, t0))
        assert tip_moved < 1e-6, f"roll moved the tip {1e3 * tip_moved:.2f} mm"

        time.sleep(0.3)  # released: a post already sent lands
        t_released = target(s)
        time.sleep(1.0)
        assert t_released is None or target(s) in (None, t_released), (
            "the target moved with the deadman released"
        )
    finally:
        s.call("DELETE", SCOPE, who="alice")
