"""The web front in a real headless Chromium (Debian's, through Playwright), as issue 13's attacker
tried it: a page served from another port of the same host, in the browser of an operator whose
operator view is open, opens that view's WebSocket and posts to the console with her cookie (the
browser sends it: another port is the same site). And the pages a user opens: the token leaves the
URL and is nowhere in the page, and each page runs under its Content-Security-Policy.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest
from conftest import ROBOT, Stack
from playwright.sync_api import Browser, BrowserContext, Page, expect
from test_browser import CHROMIUM_ARGS, FRAME_CAP_JS, UI_TIMEOUT_MS, VIEWPORT, audit, open_view, status
from test_browser import browser as browser  # the module's browser fixture, shared

pytestmark = [pytest.mark.browser, pytest.mark.timeout(400)]
assert CHROMIUM_ARGS  # the same browser as test_browser.py's

VIOLATIONS_JS = """
window.pneumaViolations = [];
document.addEventListener("securitypolicyviolation", (e) =>
  window.pneumaViolations.push(e.violatedDirective + " " + (e.blockedURI || "")));
"""

ATTACK_HTML = """<!doctype html><html><body><h1>cat pictures</h1><script>
const target = "{base}";
window.attack = {{ws: "pending", posts: []}};
const ws = new WebSocket(target.replace("http", "ws") + "/robots/{robot}/operator", ["viser-v{viser}"]);
ws.onopen = () => {{ window.attack.ws = "open"; }};
ws.onclose = (e) => {{ if (window.attack.ws !== "open") window.attack.ws = "refused " + e.code; }};
const paths = ["/robots/{robot}/operator/estop", "/api/robots/{robot}/lease", "/api/robots/{robot}/enable"];
for (const path of paths) {{
  fetch(target + path, {{method: "POST", credentials: "include", mode: "no-cors",
                         headers: {{"Content-Type": "text/plain"}}, body: "{{}}"}})
    .then(() => window.attack.posts.push(path + " sent"), (e) => window.attack.posts.push(path + " " + e));
}}
</script></body></html>"""


@pytest.fixture
def context(browser: Browser, clean: Stack) -> Iterator[BrowserContext]:
    ctx = browser.new_context(viewport=VIEWPORT)
    ctx.add_init_script(FRAME_CAP_JS)
    ctx.add_init_script(VIOLATIONS_JS)
    ctx.set_default_timeout(UI_TIMEOUT_MS)
    try:
        yield ctx
    finally:
        ctx.close()


@pytest.fixture
def attacker(clean: Stack) -> Iterator[str]:
    """A page on another port of the same host, that attacks the console's operator view."""
    import viser

    page = ATTACK_HTML.format(base=clean.base, robot=ROBOT, viser=viser.__version__).encode()

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *_: Any) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


def violations(page: Page) -> list[str]:
    return list(page.evaluate("() => window.pneumaViolations"))


def test_a_page_of_another_port_cannot_drive_the_operator_view(
    context: BrowserContext, clean: Stack, attacker: str
) -> None:
    s = clean
    victim = open_view(context, s, "operator", "alice")  # her cookie is in the browser now
    pages_before = s.call("GET", "/api/stats", who="carol").body["robots"][ROBOT]["pages"]
    n_audit = len(audit(s))
    evil = context.new_page()
    evil.goto(attacker)
    evil.wait_for_function("() => window.attack.ws !== 'pending' && window.attack.posts.length === 3")
    result = evil.evaluate("() => window.attack")
    assert result["ws"].startswith("refused"), result
    st = s.state()
    assert st["operating_state"]["state"] == "DISABLED" and st["lease"]["holder"] is None
    assert len(audit(s)) == n_audit, f"something reached the console: {audit(s)[n_audit:]}"
    assert s.call("GET", "/api/stats", who="carol").body["robots"][ROBOT]["pages"] == pages_before
    expect(status(victim)).to_contain_text("link live")  # the victim's own page is unharmed


def test_the_token_leaves_the_url_and_is_nowhere_in_the_page(context: BrowserContext, clean: Stack) -> None:
    s = clean
    token = s.tokens["alice"]
    page = open_view(context, s, "operator", "alice")
    assert page.url.startswith(s.url(f"/robots/{ROBOT}/operator")) and "token" not in page.url, page.url
    assert token not in page.content()
    assert page.evaluate("() => document.cookie") == "", "the cookie is HttpOnly"
    assert token not in str(page.evaluate("() => JSON.stringify(window.PNEUMA)"))
    (cookie,) = context.cookies()
    assert (
        cookie["httpOnly"]
        and cookie["sameSite"] == "Strict"
        and cookie["path"] == f"/robots/{ROBOT}/operator"
    )


def test_the_viser_page_runs_under_its_policy(context: BrowserContext, clean: Stack) -> None:
    """Every script, style, worker and socket the viser client needs is allowed; the one thing refused
    is eval, which viser's Gaussian-splat sorter (its embind bindings) asks for and the console,
    drawing no splats, does without."""
    page = open_view(context, clean, "operator", "alice")
    expect(page.get_by_role("button", name="Take control")).to_be_visible()
    assert set(violations(page)) <= {"script-src eval"}, violations(page)


def test_the_landing_and_the_docs_run_under_their_policy(context: BrowserContext, clean: Stack) -> None:
    s = clean
    page = context.new_page()
    page.goto(s.url(f"/?token={s.tokens['carol']}"))
    assert page.url == s.url("/")
    expect(page.locator("#who")).to_have_text("carol (monitor)")
    link = page.get_by_role("link", name="monitor")
    expect(link).to_have_attribute("href", f"/robots/{ROBOT}/monitor")  # no token in the links
    assert page.get_by_role("link", name="operator").count() == 0, "carol monitors"
    expect(page.locator("#robots td.live").first).to_contain_text(re.compile(r"live \(\d+\.\d s ago\)"))
    assert violations(page) == []
    link.click()
    expect(status(page)).to_contain_text(re.compile(r"state\s+\S+"))  # the landing's cookie opens it
    docs = context.new_page()
    docs.goto(s.url("/docs"))
    expect(docs.get_by_text("Pneuma console API").first).to_be_visible()
    expect(docs.get_by_role("button", name=re.compile("Authorize"))).to_be_visible()
    assert violations(docs) == []
