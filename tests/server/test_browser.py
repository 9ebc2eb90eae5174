"""The viser pages in a real headless Chromium (Debian's, through Playwright; never a downloaded browser).

One browser for the module, a fresh context (cookies, pages) per test. Each test starts and ends with
the robot DISABLED and its lease free (the ``clean`` fixture). The viser client renders slowly under
SwiftShader, so every wait is a Playwright wait with a generous timeout, never a sleep.
"""

from __future__ import annotations

import io
import json
import os
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import websockets
import websockets.sync.client
from conftest import ROBOT, Stack
from PIL import Image
from playwright.sync_api import Browser, BrowserContext, Locator, Page, ViewportSize, expect, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError
from pneuma.server.soak import frame_cap_js

pytestmark = [pytest.mark.browser, pytest.mark.timeout(400)]

CHROMIUM = os.environ.get("PNEUMA_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--enable-unsafe-swiftshader", "--no-sandbox"]
UI_TIMEOUT_MS = 60_000
"""Any one wait on the page. The first connect takes 3-8 s with SwiftShader on two idle cores, a click
well under a second; on two cores shared with other test runs either can take tens of seconds."""
CLICK_S = 15.0
"""A click not in the audit this long after it is a click lost (a capped page answers within a second)."""
REGISTER_TIMEOUT_MS = 90_000
"""Home moves the arm within its speed limits, then it must be still for a while before registering."""
VIEWPORT: ViewportSize = {"width": 960, "height": 640}
"""Room for the panel and the arm beside it; every pixel costs SwiftShader (1400x900 draws half as fast)."""
PAGE_FPS = 5
"""Animation frames per second the pages may draw. SwiftShader draws on the CPU: left free, the page
draws flat out (2 or 3 frames a second on two loaded cores) and answers a click 2-15 s late; capped at 5
it mostly answers within a second, and the scene still draws (which the first test checks)."""
FRAME_CAP_JS = frame_cap_js(PAGE_FPS)
"""One shared frame for every requestAnimationFrame caller, at most PAGE_FPS times a second (Playwright's
own checks run in their own world, with the browser's requestAnimationFrame)."""
API = f"/api/robots/{ROBOT}"
CONTROLS = frozenset(
    (
        "Take control",
        "Take over control",
        "Release control",
        "Enable",
        "Disable",
        "E-STOP",
        "Home",
        "Register RCM",
    )
)
"""The operator panel's buttons."""

expect.set_options(timeout=UI_TIMEOUT_MS)


# ------------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    if not Path(CHROMIUM).is_file():
        pytest.fail(
            f"no Chromium at {CHROMIUM}: the browser tests need Debian's chromium "
            "(apt-get install chromium) or PNEUMA_CHROMIUM=/path/to/chromium",
            pytrace=False,
        )
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def context(browser: Browser, clean: Stack) -> Iterator[BrowserContext]:
    """A fresh browser context; closed before ``clean`` resets the robot (fixtures tear down in reverse)."""
    ctx = browser.new_context(viewport=VIEWPORT)
    ctx.add_init_script(FRAME_CAP_JS)
    ctx.set_default_timeout(UI_TIMEOUT_MS)
    try:
        yield ctx
    finally:
        ctx.close()


# ------------------------------------------------------------------------------------- helpers
def status(page: Page) -> Locator:
    """The shared status markdown ("state **DISABLED** · mode **hold** · link live ...")."""
    return page.locator("p").filter(has_text=re.compile(r"state\s+\S+\s+·\s+mode\s+\S+\s+·\s+link"))


def open_view(ctx: BrowserContext, s: Stack, view: str, who: str) -> Page:
    """Open a robot's page with ``who``'s token and wait until the viser client shows the robot and
    the page's own panel (the console has counted the page by then)."""
    page = ctx.new_page()
    resp = page.goto(s.url(f"/robots/{ROBOT}/{view}?token={s.tokens[who]}"))
    assert resp is not None and resp.status == 200, None if resp is None else resp.status
    expect(status(page)).to_be_visible()
    expect(page.get_by_text(re.compile(r"holds? control|Monitor view: watching only")).first).to_be_visible()
    return page


def take_control(page: Page, s: Stack, who: str = "alice") -> None:
    taken = click_to_robot(page, s, page.get_by_role("button", name="Take control"), "lease", who)
    assert taken["ok"], taken
    expect(page.get_by_text(re.compile(rf"You\s+\({who}\)\s+hold control"))).to_be_visible()


NOTE_LOG_JS = """() => {
  window.pneumaNotes = [];
  const seen = (n) => {
    if (!(n instanceof Element)) return;
    for (const a of [n, ...n.querySelectorAll('[role=alert]')])
      if (a.getAttribute('role') === 'alert') window.pneumaNotes.push(a.textContent);
  };
  new MutationObserver((ms) => ms.forEach((m) => m.addedNodes.forEach(seen)))
    .observe(document.body, {childList: true, subtree: true});
}"""


def log_notifications(page: Page) -> None:
    """Keep the text of every notification the page shows (they close by themselves after a few
    seconds, which a page drawing at a few frames per second can outlast)."""
    page.evaluate(NOTE_LOG_JS)


def notifications(page: Page) -> list[str]:
    return list(page.evaluate("() => window.pneumaNotes"))


def wait_notification(page: Page, title: str) -> str:
    """The first logged notification whose text contains ``title``."""
    try:
        page.wait_for_function(
            "(t) => window.pneumaNotes.some((n) => n.includes(t))", arg=title, timeout=UI_TIMEOUT_MS
        )
    except PlaywrightTimeoutError:
        raise AssertionError(f"no {title!r} notification; the page showed {notifications(page)}") from None
    return next(n for n in notifications(page) if title in n)


def button_names(page: Page) -> set[str]:
    return {t.strip() for t in page.get_by_role("button").all_inner_texts()}


def eventually(fn: Callable[[], Any], what: str | Callable[[], str], timeout_s: float = 30.0) -> Any:
    """Poll ``fn`` until it returns something truthy (and return it); ``what`` names the wait."""
    deadline = time.monotonic() + timeout_s
    while True:
        out = fn()
        if out:
            return out
        if time.monotonic() > deadline:
            raise AssertionError(f"{what if isinstance(what, str) else what()}: not within {timeout_s} s")
        time.sleep(0.1)


def page_report(page: Page, s: Stack, button: Locator) -> str:
    """What a failed wait on the page reports: the button, the notifications, the robot, the
    console's newest audit entries and the server's last output lines."""
    st = s.state()["operating_state"]
    return (
        f"button enabled {button.is_enabled()}; notifications {notifications(page)}; robot "
        f"{st['state']} in {st['mode']}, register allowed {st['register_rcm_allowed']} "
        f"({st['register_rcm_reason']!r}); audit {s.call('GET', '/api/audit?n=5', who='carol').body}; "
        f"server output {s.server.lines[-20:]}"
    )


def gain_of(s: Stack) -> float:
    return float(s.state()["operating_state"]["haptic_gain"])


def scene_pixels(page: Page) -> np.ndarray:
    """A screenshot of the 3D canvas, left of the control panel (RGB, uint8)."""
    box = page.evaluate(
        """() => {
          const cs = [...document.querySelectorAll('canvas')].filter(c => !c.closest('.uplot'));
          if (!cs.length) return null;
          const c = cs.reduce((a, b) => (b.width * b.height > a.width * a.height ? b : a));
          const r = c.getBoundingClientRect();
          return {x: r.x, y: r.y, width: r.width, height: r.height};
        }"""
    )
    assert box is not None and box["width"] > 100 and box["height"] > 100, f"no 3D canvas: {box}"
    panel = status(page).bounding_box()
    assert panel is not None
    width = min(box["width"], panel["x"] - box["x"] - 20)
    png = page.screenshot(clip={"x": box["x"], "y": box["y"], "width": width, "height": box["height"]})
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def arm_fraction(px: np.ndarray) -> float:
    """The share of the arm's blue (the URDF's material) among the pixels; the grid and sky are grey."""
    rgb = px.astype(int)
    blue = (rgb[..., 2] - rgb[..., 0] > 40) & (rgb[..., 2] > 100)
    return float(blue.mean())


# --------------------------------------------------------------------------------------- tests
def test_operator_page_connects_and_shows_the_arm(context: BrowserContext, clean: Stack) -> None:
    s = clean
    page = open_view(context, s, "operator", "alice")
    st = s.state()["operating_state"]
    assert st["state"] == "DISABLED"
    expect(status(page)).to_contain_text(re.compile(rf"state\s+{st['state']}\s+·\s+mode\s+{st['mode']}"))
    expect(status(page)).to_contain_text("link live")
    expect(page.get_by_role("button", name="Take control")).to_be_visible()
    expect(page.get_by_text(re.compile(r"No one holds control"))).to_be_visible()
    assert CONTROLS - {"Take over control", "Release control"} <= button_names(page), button_names(page)

    last: list[float] = []

    def rendered() -> bool:
        px = scene_pixels(page)
        last[:] = [float(px.std()), arm_fraction(px)]
        return px.std() > 5.0 and arm_fraction(px) > 0.002

    eventually(rendered, lambda: f"the scene shows the arm (pixel std, arm share: {last})", timeout_s=60.0)


def audit(s: Stack) -> list[dict[str, Any]]:
    return list(s.call("GET", "/api/audit?n=200", who="carol").body)


def click_to_robot(page: Page, s: Stack, button: Locator, verb: str, who: str = "alice") -> dict[str, Any]:
    """Click ``button`` once and return the console's audit entry for the ``verb`` it sent from the
    page. The panel's controls hold still while it refreshes (server/fixed_text.py), so one click,
    with Playwright's own checks that the button is visible, stable and enabled, is one command."""
    expect(button).to_be_enabled()
    seen = {json.dumps(e, sort_keys=True) for e in audit(s)}

    def new() -> list[dict[str, Any]]:
        return [
            e
            for e in audit(s)
            if e["what"] == verb and e["via"] == "browser" and e["who"] == who
            if json.dumps(e, sort_keys=True) not in seen
        ]

    button.click()
    return dict(
        eventually(
            new, lambda: f"the {verb} click reaches the server; {page_report(page, s, button)}", CLICK_S
        )[-1]
    )


STILL_MARGIN_S = 1.5
"""The robot allows registering after 0.2 s still; the test clicks after this long, so that the
arm's last settling after home is over."""


def still_for(s: Stack, seconds: float) -> None:
    """Until the robot has allowed registering the RCM for ``seconds`` without a break."""
    since: list[float] = []

    def held() -> bool:
        if not s.state()["operating_state"]["register_rcm_allowed"]:
            since.clear()
            return False
        since[:] = since or [time.monotonic()]
        return time.monotonic() - since[0] >= seconds

    eventually(
        held, lambda: f"the robot allows register for {seconds} s: {s.state()['operating_state']}", 90.0
    )


def test_register_rcm_from_the_page(context: BrowserContext, clean: Stack) -> None:
    s = clean
    page = open_view(context, s, "operator", "alice")
    log_notifications(page)
    register = page.get_by_role("button", name="Register RCM", exact=True)
    expect(register).to_be_disabled()
    take_control(page, s)
    enabled = click_to_robot(page, s, page.get_by_role("button", name="Enable"), "enable")
    assert enabled["ok"], enabled
    s.wait_state(lambda v: v["operating_state"]["state"] == "ENABLED", timeout=30)
    homed = click_to_robot(page, s, page.get_by_role("button", name="Home"), "home")
    assert homed["ok"], homed

    # "still" flickers while the arm settles after home: click once it has held for a while
    still_for(s, STILL_MARGIN_S)
    try:
        expect(register).to_be_enabled(timeout=REGISTER_TIMEOUT_MS)
    except AssertionError:
        said = s.state()["operating_state"]
        raise AssertionError(f"Register RCM stayed disabled; the robot says {said}") from None
    expect(page.get_by_text("ready: the tool tip becomes the RCM")).to_be_visible()
    entry = click_to_robot(page, s, register, "register_rcm")
    assert entry["ok"], entry
    s.wait_state(lambda v: v["operating_state"]["rcm_registered"] and v["rcm_m"] is not None, timeout=30)
    expect(status(page)).to_contain_text("RCM registered")


def test_haptic_gain_from_the_page(context: BrowserContext, clean: Stack) -> None:
    s = clean
    st = s.state()["operating_state"]
    before, limit = float(st["haptic_gain"]), float(st["haptic_gain_max"])
    page = open_view(context, s, "operator", "alice")
    take_control(page, s)
    try:
        # the exact number input
        exact = page.get_by_label("Haptic gain (exact)")
        expect(exact).to_be_enabled()
        target = round(0.6 * limit, 1)
        if abs(target - before) < 0.5:
            target = round(0.3 * limit, 1)
        exact.fill(f"{target:g}")
        eventually(lambda: abs(gain_of(s) - target) < 1e-9, f"the robot's gain becomes {target}")

        # the slider: a click a quarter along its track (which ends at the stability limit)
        label = page.locator("label").filter(has_text=re.compile(r"^Haptic gain$"))
        slider = page.locator(f'[id="{label.get_attribute("for")}"]')
        thumb = slider.locator("[role=slider]")
        expect(thumb).to_have_attribute("aria-disabled", "false")
        assert abs(float(thumb.get_attribute("aria-valuemax") or "nan") - limit) < 1e-6
        box = slider.bounding_box()
        assert box is not None
        slider.click(position={"x": 0.25 * box["width"], "y": box["height"] / 2})

        def slid() -> bool:
            shown = float(thumb.get_attribute("aria-valuenow") or "nan")
            g = gain_of(s)
            return abs(g - target) > 0.5 and abs(g - shown) < 1e-6 and 0.1 * limit < g < 0.4 * limit

        eventually(slid, "the slider's value reaches the robot")
        set_gain = gain_of(s)

        def exact_shows(g: float) -> bool:
            return abs(float(exact.input_value() or "nan") - g) < 1e-6

        eventually(lambda: exact_shows(set_gain), "the exact input follows the slider")

        # above the stability limit: refused in the page, the robot's gain unchanged
        log_notifications(page)
        over = round(limit + 3.0, 1)
        exact.fill(f"{over:g}")
        note = wait_notification(page, "haptic_gain: refused")
        assert "stability limit" in note and f"{over:g}" in note, note
        assert gain_of(s) == set_gain
        eventually(lambda: exact_shows(set_gain), "the exact input springs back")
        assert gain_of(s) == set_gain
    finally:
        r = s.call("PUT", f"{API}/haptic_gain", {"beta": before}, who="alice")
        assert r.status == 200, r.body


@pytest.mark.parametrize("who", ["carol", "alice"])
def test_monitor_page_has_no_controls(context: BrowserContext, clean: Stack, who: str) -> None:
    """A monitor's page, and an operator's opening the monitor view: the status, no controls."""
    s = clean
    page = open_view(context, s, "monitor", who)
    expect(page.get_by_text("Monitor view: watching only.")).to_be_visible()
    expect(status(page)).to_contain_text(re.compile(r"state\s+DISABLED\s+·\s+mode\s+hold"))
    buttons = button_names(page)
    assert not buttons & CONTROLS, f"controls on a monitor page: {sorted(buttons & CONTROLS)}"
    for label in ("Haptic gain (exact)", "Mode", "Yaw (deg)"):
        expect(page.get_by_label(label, exact=True)).to_have_count(0)
    assert page.evaluate("() => window.PNEUMA.view") == "monitor"  # keys.js stays idle
    assert s.tokens[who] not in page.content(), "the page never holds its token"


def test_pages_need_a_valid_token(context: BrowserContext, clean: Stack) -> None:
    s = clean
    page = context.new_page()
    sockets: list[str] = []
    page.on("websocket", lambda ws: sockets.append(ws.url))
    for path in (
        f"/robots/{ROBOT}/operator",
        f"/robots/{ROBOT}/monitor",
        f"/robots/{ROBOT}/operator?token=nope",
    ):
        resp = page.goto(s.url(path))
        assert resp is not None and resp.status == 401, (path, None if resp is None else resp.status)
        expect(page.locator("h1")).to_have_text("401")
        expect(page.get_by_text("this page needs its token")).to_be_visible()
        assert page.locator("canvas").count() == 0
    resp = page.goto(s.url(f"/robots/{ROBOT}/operator?token={s.tokens['carol']}"))
    assert resp is not None and resp.status == 403
    expect(page.get_by_text(re.compile(r"carol is a monitor"))).to_be_visible()
    assert page.locator("canvas").count() == 0
    assert sockets == [], sockets  # no viser client started
    # and the scene's WebSocket itself turns a tokenless client away
    ws_url = s.url(f"/robots/{ROBOT}/operator").replace("http://", "ws://")
    with pytest.raises(websockets.InvalidHandshake):
        websockets.sync.client.connect(ws_url, subprotocols=[websockets.Subprotocol("viser-v1.1.0")]).close()


def test_escape_estops_the_robot_whoever_holds_the_lease(context: BrowserContext, clean: Stack) -> None:
    s = clean
    assert s.call("POST", f"{API}/lease", who="bob").status == 200
    assert s.call("POST", f"{API}/enable", who="bob").status == 200
    s.wait_state(lambda v: v["operating_state"]["state"] == "ENABLED")
    page = open_view(context, s, "operator", "alice")
    expect(page.get_by_text(re.compile(r"bob\s+holds control"))).to_be_visible()
    expect(status(page)).to_contain_text(re.compile(r"state\s+ENABLED"))
    with page.expect_response(lambda r: r.url.endswith(f"/robots/{ROBOT}/operator/estop")) as estop:
        page.keyboard.press("Escape")
    assert estop.value.status == 200, estop.value.text()
    st = s.wait_state(lambda v: v["operating_state"]["state"] == "FAULT", timeout=30)
    assert "estop" in st["operating_state"]["faults"]
    assert st["lease"]["holder"] == "bob"  # the e-stop did not need, nor take, the lease
    expect(status(page)).to_contain_text(re.compile(r"state\s+FAULT"))


# ----------------------------------------------------------------------------------------- replay
@pytest.mark.browser
def test_a_replay_drives_the_scene_and_its_controls(browser: Browser, stack: Stack, tmp_path: Path) -> None:
    """A recording of the robot, played by ``pneuma replay --console``, shows in the headless browser
    as the replayed robot (io replay) with the Replay panel; Pause there pauses the player."""
    import sys

    import zenoh
    from conftest import Proc, free_port
    from pneuma.robot.node.config import client_config
    from pneuma.robot.recording.writer import Recorder

    path = tmp_path / "arm1.mcap"
    session = zenoh.open(client_config(stack.zenoh_endpoint))
    try:
        rec = Recorder().start(session, ROBOT, path)
        time.sleep(3.0)
        summary = rec.stop()
    finally:
        session.close()
    assert summary.messages > 100, summary.format()
    port, zport = free_port(), free_port()
    env = dict(os.environ, PNEUMA_HOME=str(tmp_path / "home"), PYTHONUNBUFFERED="1")
    argv = [sys.executable, "-m", "pneuma.robot.cli.main", "replay", str(path), "--console", "--loop"]
    player = Proc([*argv, "--port", str(port), "--listen", f"tcp/127.0.0.1:{zport}"], env)
    try:
        url = player.wait_for("operator: ").split("operator: ", 1)[1].strip()
        ctx = browser.new_context(viewport=VIEWPORT)
        ctx.add_init_script(FRAME_CAP_JS)
        ctx.set_default_timeout(UI_TIMEOUT_MS)
        try:
            page = ctx.new_page()
            resp = page.goto(url)
            assert resp is not None and resp.status == 200
            expect(page.get_by_text(re.compile(r"arm1\s+·\s+replay"))).to_be_visible()
            expect(page.get_by_text("arm1.mcap")).to_be_visible()
            page.get_by_role("button", name="Pause").click()
            expect(page.get_by_text(re.compile(r"·\s+paused"))).to_be_visible()
            expect(page.get_by_role("button", name="Play")).to_be_visible()
            assert page.get_by_role("button", name="Enable").count() == 0  # a replay takes no commands
        finally:
            ctx.close()
    finally:
        player.stop()
