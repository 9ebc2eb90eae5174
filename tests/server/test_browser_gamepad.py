"""The operator page's gamepad (web/static/gamepad.js) in a real headless Chromium, with a pad the test
puts in the page: ``navigator.getGamepads`` answers a standard-mapping pad whose sticks and buttons the
test sets. The pivot target read back is the one the console streams (``console_target``), what the
page sent is the console's audit."""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable

import pytest
from conftest import ROBOT, Stack
from playwright.sync_api import BrowserContext, Page, expect
from playwright.sync_api import Error as PlaywrightError
from pneuma.server.console import pivot_rate_limits
from test_browser import API, eventually, open_view
from test_browser import browser as browser  # the module's browser fixture, shared
from test_browser import context as context

pytestmark = [pytest.mark.browser, pytest.mark.timeout(400)]

FAKE_DEVICE_JS = """(() => {
  const pad = {connected: true, deadman: DEADMAN, axes: Array(N_AXES).fill(0),
               buttons: Array.from({length: N_BUTTONS}, () => ({pressed: false, touched: false, value: 0}))};
  window.pneumaPad = pad;
  const now = () => ({id: "ID", index: 0, connected: true, mapping: "MAPPING",
    timestamp: performance.now(), axes: pad.axes.slice(), buttons: pad.buttons.map((b) => ({...b}))});
  Object.defineProperty(navigator, "getGamepads", {configurable: true,
                                                   value: () => [pad.connected ? now() : null]});
  // the page's visibility and focus are the test's too: a headless window's own can change under a
  // loaded host (a real blur with no focus after it, seen in CI), which is not what a step tests
  const view = {visible: true, focused: true};
  window.pneumaView = view;
  Object.defineProperty(document, "visibilityState", {configurable: true,
                                                      get: () => (view.visible ? "visible" : "hidden")});
  Object.defineProperty(document, "hasFocus", {configurable: true, value: () => view.focused});
})();"""


def fake_device_js(name: str, mapping: str, n_axes: int, n_buttons: int, deadman: int) -> str:
    """A page-injected input device (``window.pneumaPad``: its axes, buttons and the deadman's index)."""
    subs = {"ID": name, "MAPPING": mapping, "N_AXES": n_axes, "N_BUTTONS": n_buttons, "DEADMAN": deadman}
    out = FAKE_DEVICE_JS
    for k, v in subs.items():
        out = out.replace(k, str(v))
    return out


FAKE_PAD_JS = fake_device_js("test pad (STANDARD GAMEPAD)", "standard", 4, 17, 4)
FAKE_3D_MOUSE_JS = fake_device_js("3Dconnexion SpaceMouse Compact (Vendor: 256f Product: c635)", "", 6, 2, 0)
"""A 3D mouse as Chromium lists it: no standard mapping, six axes (x, y, z, rx, ry, rz), two buttons."""
PAD_STATE_JS = (
    "() => JSON.stringify({...window.PNEUMA_PAD.state, visibility: document.visibilityState,"
    " focus: document.hasFocus(), view: window.pneumaView, href: location.href})"
)
HOLD_S = 2.0
"""The issue's figure: released, nothing moves for 2 s."""
SETTLE_S = 0.3
"""Long enough for a post already sent when the pad stopped to land (the page sends every 20 ms)."""


def set_pad(page: Page, deadman: bool, axes: tuple[float, ...] = (0, 0, 0, 0)) -> None:
    page.evaluate(
        "([held, axes]) => { const p = window.pneumaPad; p.axes = p.axes.map((_, i) => axes[i] || 0);"
        " p.buttons[p.deadman] = {pressed: held, touched: held, value: held ? 1 : 0}; }",
        [deadman, list(axes)],
    )


def target(s: Stack) -> list[float] | None:
    """The pivot target the console streams; None once the robot has left pivot mode (on a loaded
    host its 250 ms servo watchdog can trip: the robot holds, and the console drops its target)."""
    t = s.state()["console_target"]
    return None if t is None else [float(x) for x in t]


def pivoting(s: Stack) -> list[float]:
    """The target, in pivot mode again with the target where the tool is if the watchdog tripped."""
    t = target(s)
    if t is not None:
        return t
    assert s.call("POST", f"{API}/mode", {"mode": "pivot"}, who="alice").status == 200
    pm = s.wait_state(lambda v: v["pivot_measured"] is not None)["pivot_measured"]
    put = dict(zip(("yaw_rad", "pitch_rad", "depth_m", "roll_rad"), pm, strict=True))
    r = s.call("PUT", f"{API}/pivot", put, who="alice")
    assert r.status == 200, r.body
    t = target(s)
    assert t is not None
    return t


def last_sent(s: Stack) -> str:
    """When the console last took a pivot target from the page (the audit's newest accepted browser
    pivot; a refused one, as a fresh press on a page without the lease sends, moves nothing)."""
    tail = s.call("GET", "/api/audit?n=100", who="carol").body
    took = [e["time"] for e in tail if e["what"] == "pivot" and e["via"] == "browser" and e["ok"]]
    return max(took, default="")


def grips(s: Stack) -> list[float]:
    """The grip closures the page sent, newest last."""
    tail = s.call("GET", "/api/audit?n=100", who="carol").body
    return [e["payload"]["closure"] for e in tail if e["what"] == "grip" and e["via"] == "browser"]


def pivot_ready(s: Stack) -> None:
    """Alice's lease, enabled, homed, the RCM registered and the tool in by 50 mm in pivot mode,
    through the API (the page's own clicks are test_browser.py's)."""
    assert s.call("POST", f"{API}/lease", who="alice").status == 200
    assert s.call("POST", f"{API}/enable", who="alice").status == 200
    assert s.call("POST", f"{API}/home", who="alice").status == 200
    s.wait_state(lambda v: not v["operating_state"]["is_busy"], timeout=30)

    def registered() -> bool:
        return s.call("POST", f"{API}/rcm/register", who="alice").status == 200

    eventually(registered, lambda: f"the RCM registers; robot: {s.state()['operating_state']}", 40.0)
    assert s.call("POST", f"{API}/mode", {"mode": "pivot"}, who="alice").status == 200
    put = {"yaw_rad": 0.0, "pitch_rad": 0.0, "depth_m": 0.05, "roll_rad": 0.0}
    r = s.call("PUT", f"{API}/pivot", put, who="alice")
    assert r.status == 200, r.body


def holds(s: Stack, what: str, before: Callable[[], None] | None = None, hold_s: float = HOLD_S) -> None:
    """After ``before`` (the pad stopped), the page sends nothing for ``hold_s`` and the target stays
    where it is (unless the robot's watchdog dropped it)."""
    if before is not None:
        before()
    time.sleep(SETTLE_S)
    t0, sent0 = target(s), last_sent(s)
    time.sleep(hold_s)
    t1, sent1 = target(s), last_sent(s)
    assert sent1 == sent0, f"{what}: the page sent a pivot target at {sent1} (before: {sent0})"
    assert t0 is None or t1 is None or t1 == t0, f"{what}: the target moved from {t0} to {t1}"


def seen(page: Page, restore: str) -> None:
    """``restore`` run in the page, then wait until its script sees it visible and focused."""
    page.evaluate(restore)
    ok = "() => document.visibilityState === 'visible' && document.hasFocus()"
    try:
        page.wait_for_function(ok, timeout=5000)
    except PlaywrightError as exc:
        raise AssertionError(
            f"the page is not back to visible and focused: {page.evaluate(PAD_STATE_JS)}"
        ) from exc


def press(page: Page, axes: tuple[float, ...]) -> None:
    """A fresh press of the deadman (released first, long enough for the page's 20 ms poll)."""
    set_pad(page, deadman=False)
    time.sleep(0.1)
    set_pad(page, deadman=True, axes=axes)


def drives_yaw(page: Page, s: Stack, stick_x: float) -> None:
    """A fresh press of the deadman with the left stick at ``stick_x`` moves the yaw target the
    other way (stick right is right on the screen: -yaw, as the right arrow key), and nothing else.
    A tripped watchdog (the robot in hold, the page refused) is set up again and pressed anew."""
    t0 = [pivoting(s)]
    press(page, (stick_x, 0, 0, 0))

    def moved() -> list[float] | None:
        t = target(s)
        if t is None:
            t0[0] = pivoting(s)
            press(page, (stick_x, 0, 0, 0))
            return None
        return t if -math.copysign(1.0, stick_x) * (t[0] - t0[0][0]) > math.radians(2) else None

    def why() -> str:
        return f"yaw from {t0} moves for stick x {stick_x}: {target(s)}; pad {page.evaluate(PAD_STATE_JS)}"

    t1 = eventually(moved, why, 30.0)
    assert t1[1:] == pytest.approx(t0[0][1:], abs=1e-9), (t0, t1)


def test_the_deadman_gates_the_sticks(context: BrowserContext, clean: Stack) -> None:
    s = clean
    context.add_init_script(FAKE_PAD_JS)
    page = open_view(context, s, "operator", "alice")  # first: its loading takes the host's cores
    page.wait_for_function("() => window.PNEUMA_PAD !== undefined")
    mapping = page.get_by_text(re.compile(r"Hold\s+LB\s+\(the deadman\)"))
    expect(mapping).to_contain_text(f"{math.degrees(pivot_rate_limits()[0]):.0f} deg/s")
    pivot_ready(s)
    holds(s, "stick right without the deadman", lambda: set_pad(page, deadman=False, axes=(1.0, 0, 0, 0)))

    drives_yaw(page, s, 1.0)

    # the page's rates carry made_ms: the robot times them, and /api/stats shows it (latency in view)
    def applied() -> dict | None:
        return s.call("GET", "/api/stats", who="carol").body["robots"][ROBOT]["input_to_applied"]

    timed = eventually(applied, lambda: f"the page's rates timed by the robot: {applied()}", 10.0)
    assert timed["count"] > 0 and 0.0 < timed["p50_s"] < 1.0, timed
    page.evaluate("() => { window.pneumaPad.buttons[7] = {pressed: true, touched: true, value: 0.8}; }")
    eventually(lambda: 0.8 in grips(s), lambda: f"RT at 0.8 grips: {grips(s)}", 20.0)
    holds(s, "deadman released", lambda: set_pad(page, deadman=False, axes=(1.0, 0, 0, 0)))
    assert "deadman released" in page.locator("#pneuma-gamepad-state").inner_text()

    drives_yaw(page, s, -1.0)
    hide = "() => { window.pneumaView.visible = false; }"  # the script polls: no event needed
    holds(s, "page hidden, deadman held", lambda: page.evaluate(hide), hold_s=1.0)
    seen(page, "() => { window.pneumaView.visible = true; }")

    drives_yaw(page, s, 1.0)
    unfocus = "() => { window.pneumaView.focused = false; }"
    holds(s, "window blurred", lambda: page.evaluate(unfocus), 1.0)
    holds(s, "a fresh press on a blurred page", lambda: press(page, (1.0, 0, 0, 0)), 1.0)

    seen(page, "() => { window.pneumaView.focused = true; }")
    drives_yaw(page, s, -1.0)
    holds(s, "pad disconnected", lambda: page.evaluate("() => { window.pneumaPad.connected = false; }"), 1.0)

    page.evaluate("() => { window.pneumaPad.connected = true; }")  # deadman held: not a fresh press
    holds(s, "pad back with the deadman held", hold_s=1.0)
    set_pad(page, deadman=False)
    pivoting(s)
    page.wait_for_function("() => window.PNEUMA_PAD.state.why === 'deadman released'")
    assert s.call("POST", f"{API}/lease", {"takeover": True}, who="bob").status == 200
    press(page, (1.0, 0, 0, 0))
    page.wait_for_function("() => window.PNEUMA_PAD.state.why.startsWith('refused')")
    assert "bob holds control" in page.evaluate("() => window.PNEUMA_PAD.state.why")
    holds(s, "alice's pad, bob's lease", lambda: press(page, (1.0, 0, 0, 0)))


def test_a_rate_past_the_speed_limit_is_refused(clean: Stack) -> None:
    s = clean
    top = pivot_rate_limits()[0]
    r = s.call("POST", f"{API}/pivot/rate", {"yaw_rad_s": 2 * top, "dt_s": 0.02}, who="alice")
    assert r.status == 422, r.body
    assert f"yaw_rad_s {2 * top:g} is past the limit: valid is [-{top:g}, {top:g}]" in r.body["detail"], (
        r.body
    )
    r = s.call("POST", f"{API}/pivot/rate", {"yaw_rad_s": 0.1, "dt_s": 1.0}, who="alice")
    assert r.status == 422 and "dt_s" in r.body["detail"], r.body
    boot = s.call("GET", f"/robots/{ROBOT}/operator", token=s.tokens["alice"])
    assert boot.status == 200 and f'"yaw_rad_s": {top}' in str(boot.body), "the page's limits are the robot's"


def test_a_3d_mouse_drives_the_pivot_with_its_left_button_held(context: BrowserContext, clean: Stack) -> None:
    """A 3D mouse (six axes, two buttons, no standard mapping): nothing moves until its left button
    is held; then sliding the cap right is right (-yaw) and pressing it is deeper; released, it holds."""
    s = clean
    context.add_init_script(FAKE_3D_MOUSE_JS)
    page = open_view(context, s, "operator", "alice")
    page.wait_for_function("() => window.PNEUMA_PAD !== undefined")
    expect(page.get_by_text(re.compile(r"A 3D mouse: hold its left button"))).to_be_visible()
    pivot_ready(s)
    holds(
        s,
        "the cap slid right, the button up",
        lambda: set_pad(page, deadman=False, axes=(1.0, 0, 0, 0, 0, 0)),
    )
    expect(page.locator("#pneuma-gamepad-state")).to_contain_text("3D mouse connected")

    def drive(axes: tuple[float, ...], index: int, sign: float, enough: float) -> None:
        t0 = [pivoting(s)]
        press(page, axes)

        def moved() -> list[float] | None:
            t = target(s)
            if t is None:  # the robot's watchdog on a loaded host: in pivot mode again, pressed anew
                t0[0] = pivoting(s)
                press(page, axes)
                return None
            return t if sign * (t[index] - t0[0][index]) > enough else None

        t1 = eventually(moved, lambda: f"{axes} moves {index} from {t0}: {target(s)}", 30.0)
        others = [i for i in range(4) if i != index]
        assert [t1[i] for i in others] == pytest.approx([t0[0][i] for i in others], abs=1e-9), (t0, t1)

    drive((1.0, 0, 0, 0, 0, 0), 0, -1.0, math.radians(2))  # slid right: -yaw
    drive((0, 0, 1.0, 0, 0, 0), 2, 1.0, 0.003)  # pressed: 3 mm deeper
    holds(s, "the button released", lambda: set_pad(page, deadman=False, axes=(1.0, 0, 1.0, 0, 0, 0)))
