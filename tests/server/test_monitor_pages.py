"""Monitor pages through a real console (``pneuma server`` and ``pneuma robot`` processes), each a
viser WebSocket client of the page's public URL (server/page_load.py): with no page the scene computes
no frame; with pages each page gets the scene's frames, and a page that stops reading does not slow
the others; when the pages go, the scene stops again. And one monitor page in Chromium (the browser
tests' fixtures) draws the arm from the fan-out."""

from __future__ import annotations

import asyncio
import time
from typing import Any

from conftest import ROBOT, Stack
from playwright.sync_api import BrowserContext, expect
from pneuma.server.page_load import PageClient
from test_browser import arm_fraction, browser, context, eventually, open_view, scene_pixels, status  # noqa: F401

WINDOW_S = 3.0


def stats(stack: Stack) -> dict[str, Any]:
    r = stack.call("GET", "/api/stats", who="carol")
    assert r.status == 200, r.body
    return dict(r.body["robots"][ROBOT])


def wait_no_pages(stack: Stack, timeout_s: float = 15.0) -> None:
    deadline = time.monotonic() + timeout_s
    while stats(stack)["pages"] != 0:
        assert time.monotonic() < deadline, "pages still open"
        time.sleep(0.2)


def frames_over(stack: Stack, seconds: float) -> int:
    a = stats(stack)["scene_frames"]
    time.sleep(seconds)
    return int(stats(stack)["scene_frames"] - a)


def test_pages_get_every_frame_a_stalled_one_slows_none_and_no_page_no_work(stack: Stack) -> None:
    wait_no_pages(stack)
    time.sleep(0.5)
    assert frames_over(stack, 1.0) == 0, "the scene computed frames with no page open"
    ws = stack.base.replace("http://", "ws://")
    url = f"{ws}/robots/{ROBOT}/monitor"
    token = stack.tokens["carol"]

    async def run() -> tuple[list[PageClient], PageClient, int, float, float, int]:
        stop = asyncio.Event()
        pages = [PageClient(url, token) for _ in range(3)]
        stalled = PageClient(url, token, read_delay_s=3600.0)  # reads its first window, then never
        clients = [*pages, stalled]
        connected = [asyncio.Event() for _ in clients]
        tasks = [asyncio.create_task(c.run(e, stop)) for c, e in zip(clients, connected, strict=True)]
        for e in connected:
            await asyncio.wait_for(e.wait(), 30)
        await asyncio.sleep(2.0)  # every page has its first state, the stalled one's buffers full
        loop = asyncio.get_running_loop()
        t0 = time.monotonic()
        frames = await loop.run_in_executor(None, frames_over, stack, WINDOW_S)
        t1 = time.monotonic()
        open_pages = (await loop.run_in_executor(None, stats, stack))["pages"]
        stop.set()
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        return pages, stalled, frames, t0, t1, open_pages

    pages, stalled, frames, t0, t1, open_pages = asyncio.run(run())
    assert open_pages == 4
    assert frames >= 10 * WINDOW_S, f"the scene ran {frames / WINDOW_S:.0f} frames/s with pages open"
    for p in pages:
        assert not p.error, p.error
        got = sum(1 for t in p.moves if t0 <= t <= t1)
        # the robot idles (its readings move by their noise): most frames move the arm's links
        assert got >= 0.5 * frames, f"a page got {got} scene updates of {frames} frames"
    assert len(stalled.moves) <= 2, "the stalled page read more than it asked for"
    wait_no_pages(stack)
    time.sleep(0.5)
    assert frames_over(stack, 1.0) == 0, "the scene went on computing after the last page closed"


def test_a_monitor_page_in_a_browser_draws_the_arm_from_the_fanout(
    context: BrowserContext,  # noqa: F811  (test_browser's fixture)
    clean: Stack,
) -> None:
    """Chromium's viser client on the monitor view: the shared scene (the arm's meshes, the status)
    comes from the fan-out's windows, its own text ("Monitor view") from its own connection."""
    page = open_view(context, clean, "monitor", "carol")
    expect(status(page)).to_contain_text("link live")
    last: list[float] = []

    def rendered() -> bool:
        px = scene_pixels(page)
        last[:] = [float(px.std()), arm_fraction(px)]
        return px.std() > 5.0 and arm_fraction(px) > 0.002

    eventually(rendered, lambda: f"the monitor page shows the arm (pixel std, arm share: {last})", 60.0)
    assert stats(clean)["pages"] >= 1
