"""The console's front door: a pure ASGI layer in front of FastAPI, before any route or body parsing.

1. **Origin.** A browser names the page that made a request in ``Origin``. Every WebSocket handshake
   and every state-changing request (POST, PUT, PATCH, DELETE) whose Origin is not the console's own
   (its scheme, host and port, as the browser addressed it) is refused with 403 and the reason: a page
   served from elsewhere, even another port of the same host, cannot drive the console with the
   victim's cookie. A request without Origin is not a browser's (browsers send it on every WebSocket
   and every non-GET request) and goes on to the token check.
2. **Authentication before the body.** A request that carries a body must first show a valid token
   (``Authorization: Bearer`` or, on the pages' own routes, their cookie): without one it is answered
   401 before a byte of its body is read. A body over :data:`~pneuma.server.access.limits.WEB`'s cap
   is answered 413 from its Content-Length, or as soon as a body without one passes the cap.
3. **Headers.** Every response gets Content-Security-Policy (a route may set its own), X-Frame-Options
   DENY, Referrer-Policy no-referrer and X-Content-Type-Options nosniff.
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable, MutableMapping
from http.cookies import SimpleCookie
from typing import Any

from pneuma.server.access.limits import WEB, WebLimits
from pneuma.server.access.tokens import Identity, TokenStore

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

PAGE_COOKIE = "pneuma_token"
"""A view page's cookie, scoped to its path (``/robots/<id>/<view>``): its page, socket and keys."""
CONSOLE_COOKIE = "pneuma_console"
"""The landing page's cookie, scoped to ``/robots``: the robot list and every view linked from it."""
STATE_CHANGING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
NO_AUTH_PATHS = frozenset({"/api/health"})

DEFAULT_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
"""The landing page, the API docs, static files and the API's JSON: nothing inline, nothing foreign."""


def viser_csp(nonce: str) -> str:
    """The viser client page's policy. viser 1.1 ships its client as one HTML page whose inline script
    (allowed by ``nonce``) unpacks a zstd WebAssembly decoder ('wasm-unsafe-eval'), then inserts the
    app as an inline module script (given the same nonce) and an inline style; the app's CSS-in-JS
    inserts more styles ('unsafe-inline' for styles only), starts its mesh decoders and splat sorter
    as workers from blob: URLs, loads textures from blob: and data: URLs, and opens its WebSocket to
    the page's own origin (connect-src 'self' covers ws: and wss: there)."""
    return (
        f"default-src 'none'; script-src 'nonce-{nonce}' 'wasm-unsafe-eval' blob:; "
        "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; "
        "connect-src 'self' blob: data:; worker-src 'self' blob:; object-src 'none'; "
        "base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
    )


SECURITY_HEADERS = (
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"x-content-type-options", b"nosniff"),
)


def header(scope: Scope, name: bytes) -> str | None:
    for k, v in scope.get("headers", ()):
        if k == name:
            return str(v.decode("latin-1"))
    return None


def own_origin(scope: Scope) -> str:
    """The console's origin as this request's client addressed it: scheme, then the Host header."""
    secure = scope.get("scheme") in ("https", "wss")
    host = header(scope, b"host")
    if host is None:
        server = scope.get("server") or ("127.0.0.1", 443 if secure else 80)
        host = f"{server[0]}:{server[1]}"
    default_port = ":443" if secure else ":80"
    if host.endswith(default_port):
        host = host[: -len(default_port)]
    return f"{'https' if secure else 'http'}://{host.lower()}"


def origin_refusal(scope: Scope) -> str | None:
    """Why the request's Origin is refused, or None when it is absent or the console's own."""
    origin = header(scope, b"origin")
    if origin is None:
        return None
    mine = own_origin(scope)
    if origin.lower().rstrip("/") == mine:
        return None
    return f"cross-origin request refused: Origin {origin[:100]!r} is not this console's ({mine})"


def bearer(scope: Scope) -> str | None:
    auth = header(scope, b"authorization") or ""
    return auth[7:].strip() if auth[:7].lower() == "bearer " else None


def cookies(scope: Scope) -> dict[str, str]:
    raw = header(scope, b"cookie")
    if not raw:
        return {}
    jar: SimpleCookie = SimpleCookie()
    try:
        jar.load(raw)
    except Exception:  # a malformed Cookie header is no cookie
        return {}
    return {k: m.value for k, m in jar.items()}


def page_token(scope: Scope) -> str | None:
    """The token a page request carries: the bearer header (scripts), its own cookie, the console's."""
    jar = cookies(scope)
    return bearer(scope) or jar.get(PAGE_COOKIE) or jar.get(CONSOLE_COOKIE)


class WebGuard:
    """The ASGI middleware (see the module's docstring)."""

    def __init__(self, app: ASGIApp, tokens: TokenStore, limits: WebLimits = WEB) -> None:
        self.app = app
        self.tokens = tokens
        self.limits = limits

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "websocket":
            why = origin_refusal(scope)
            if why is not None:
                await self._deny_websocket(scope, receive, send, why)
                return
        elif scope["type"] == "http":
            refused = self._refuse_http(scope)
            if refused is not None:
                await _json(send, *refused)
                return
            if scope["method"] in STATE_CHANGING:
                capped = await self._capped(scope, receive, send)
                if capped is None:
                    return
                receive = capped
            send = _with_headers(send)
        await self.app(scope, receive, send)

    def _refuse_http(self, scope: Scope) -> tuple[int, str] | None:
        if scope["method"] not in STATE_CHANGING:
            return None
        why = origin_refusal(scope)
        if why is not None:
            return 403, why
        path: str = scope.get("path", "")
        if path in NO_AUTH_PATHS:
            return None
        token = bearer(scope) if path.startswith("/api/") else page_token(scope)
        if self.identity(token) is None:
            return 401, "a valid token is needed: Authorization: Bearer TOKEN (pneuma token --role ...)"
        length = header(scope, b"content-length")
        if length is not None:
            try:
                n = int(length)
            except ValueError:
                return 400, f"Content-Length {length[:40]!r} is not a number of bytes"
            if n > self.limits.max_body_bytes:
                return 413, self._too_large(n)
        return None

    def identity(self, token: str | None) -> Identity | None:
        return self.tokens.verify(token)

    def _too_large(self, n: int | None) -> str:
        size = "over the cap" if n is None else f"{n} bytes"
        return f"request body of {size}: at most {self.limits.max_body_bytes} bytes"

    async def _capped(self, scope: Scope, receive: Receive, send: Send) -> Receive | None:
        """``receive`` for a body within the cap. Without a Content-Length the body is read here (at
        most the cap) and handed on whole; past the cap the request is answered 413 (None)."""
        if header(scope, b"content-length") is not None:
            return receive
        chunks, size = [], 0
        while True:
            msg = await receive()
            if msg["type"] != "http.request":
                return _replay([msg], receive)
            chunks.append(msg.get("body", b""))
            size += len(chunks[-1])
            if size > self.limits.max_body_bytes:
                await _json(send, 413, self._too_large(None))
                return None
            if not msg.get("more_body", False):
                whole = {"type": "http.request", "body": b"".join(chunks), "more_body": False}
                return _replay([whole], receive)

    async def _deny_websocket(self, scope: Scope, receive: Receive, send: Send, why: str) -> None:
        msg = await receive()
        if msg["type"] != "websocket.connect":
            return
        body = json.dumps({"detail": why}).encode()
        if "websocket.http.response" in scope.get("extensions", {}):
            await send(
                {
                    "type": "websocket.http.response.start",
                    "status": 403,
                    "headers": [
                        (b"content-type", b"application/json"),
                        (b"content-length", str(len(body)).encode()),
                    ],
                }
            )
            await send({"type": "websocket.http.response.body", "body": body})
        else:
            await send({"type": "websocket.close", "code": 4403, "reason": why[:120]})


def _replay(messages: list[Message], then: Receive) -> Receive:
    """``messages`` first, then what ``then`` receives (the client's disconnect, when it comes)."""
    pending = list(messages)

    async def receive() -> Message:
        if pending:
            return pending.pop(0)
        return await then()

    return receive


def _with_headers(send: Send) -> Send:
    async def wrapped(msg: Message) -> None:
        if msg["type"] == "http.response.start":
            headers = list(msg.get("headers", []))
            names = {k.lower() for k, _ in headers}
            if b"content-security-policy" not in names:
                headers.append((b"content-security-policy", DEFAULT_CSP.encode()))
            headers.extend(h for h in SECURITY_HEADERS if h[0] not in names)
            msg = {**msg, "headers": headers}
        await send(msg)

    return wrapped


async def _json(send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        (b"connection", b"close"),
        (b"content-security-policy", DEFAULT_CSP.encode()),
        *SECURITY_HEADERS,
    ]
    if status == 401:
        headers.append((b"www-authenticate", b"Bearer"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
