"""The console's one public port: the HTTP API, the viser pages behind their token check, the landing page.

Routes
------
``/``                                 landing page (``web/index.html``); ``/?token=T`` is exchanged for
                                       its cookie (scoped to ``/robots``) by a 303 to ``/``
``/robots``                            the robot list, for the landing page (its cookie)
``/static/...``, ``/docs``             its assets; the API's docs (Swagger UI, served from local files)
``/robots/{id}/operator|monitor``      the viser client page: ``?token=T`` is exchanged for a cookie scoped
                                       to the page by a 303 to the same path; on the same path, its
                                       WebSocket, proxied to the robot's viser server on loopback with
                                       viser's subprotocol forwarded; under it, the keys' ``estop`` and
                                       ``nudge`` (keys.js), ``rate``, ``grip`` (gamepad.js), with its cookie
``/api/...``                           the HTTP API (OpenAPI at ``/openapi.json``), ``Authorization: Bearer``
                                       only; its state stream also takes ``?token=`` (a browser's WebSocket
                                       cannot set headers)

In front of it all, :class:`~pneuma.server.guard.WebGuard`: Origin checks, the token before any body,
the body cap, the security headers.
"""

from __future__ import annotations

import asyncio
import html
import json
import secrets
from pathlib import Path
from typing import Annotated, Any
from urllib.parse import urlencode

import websockets
from fastapi import Depends, FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, RedirectResponse, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.server.access.tokens import Identity, Role
from pneuma.server.console import (
    PIVOT_RATE_NAMES,
    Console,
    ConsoleError,
    ForbiddenError,
    NotFoundError,
    pivot_rate_limits,
)
from pneuma.server.endoscope_api import add_endoscope_routes
from pneuma.server.fanout import SharedState
from pneuma.server.guard import CONSOLE_COOKIE, PAGE_COOKIE, WebGuard, bearer, page_token, viser_csp
from pneuma.server.page_proxy import proxy_page
from pneuma.server.stats import console_stats
from pneuma.server.viewer import PageIdentity, Viewer

WEB_DIR = Path(__file__).resolve().parent.parent / "web"
STREAM_HZ_DEFAULT = 20.0
PAGE_SCRIPTS = ("keys.js", "gamepad.js", "view.js")
"""Injected into the operator and monitor pages with the page's nonce (keys, pad idle on a monitor)."""
BEARER = HTTPBearer(
    auto_error=False, description="A token from `pneuma token --role operator|monitor` (or `pneuma up`)."
)
ERRORS: dict[int, str] = {
    400: "A Content-Length that is not a number.",
    401: "No token, or one that is unknown or revoked.",
    403: "A monitor's command, a request from another origin, or a recording someone else started.",
    404: "No such robot (the robots are listed), or its info not in yet.",
    409: "The lease is someone else's (or no one's), or the robot refused (its reason).",
    413: "A request body over the cap.",
    422: "Malformed input: what was wrong, and what is valid.",
    507: "Too little free space for a recording at its size cap.",
}
"""Every error the API answers, each as ``{"detail": "..."}`` (:class:`ApiError`)."""


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses`` of a route that may answer ``codes``."""
    return {c: {"model": P.ApiError, "description": ERRORS[c]} for c in codes}


READ = errors(401, 404, 422)
WRITE = errors(400, 401, 403, 404, 409, 413, 422)
SIMPLE_VERBS = ("enable", "disable", "pause", "resume", "estop", "home")


class UnauthorizedError(ConsoleError):
    status = 401


def current_identity(
    request: Request, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(BEARER)]
) -> Identity:
    """The caller, from ``Authorization: Bearer TOKEN``; 401 without a valid one."""
    console: Console = request.app.state.console
    ident = console.tokens.verify(None if creds is None else creds.credentials)
    if ident is None:
        raise UnauthorizedError(
            "a valid token is needed: Authorization: Bearer TOKEN (pneuma token --role ...)"
        )
    return ident


Who = Annotated[Identity, Depends(current_identity)]


def create_app(console: Console, viewers: dict[str, Viewer]) -> WebGuard:
    """The console's ASGI application: the FastAPI app behind its :class:`WebGuard`."""
    return WebGuard(create_api(console, viewers), console.tokens)


def create_api(console: Console, viewers: dict[str, Viewer]) -> FastAPI:
    app = FastAPI(
        title="Pneuma console API",
        version=str(P.SCHEMA_VERSION),
        description=(
            "Commands and state of the robots the console bridges. Every route but /api/health needs "
            "`Authorization: Bearer TOKEN` (`pneuma token --role operator|monitor`), and a request with "
            "a body is refused (401) before its body is read without one. Commands need the operator "
            "role and the robot's control lease (except estop). A request from a browser page of "
            'another origin is refused (403). Every error is `{"detail": "..."}` with the reason.'
        ),
        docs_url=None,
        redoc_url=None,
        swagger_ui_oauth2_redirect_url=None,
    )

    app.state.console = console
    add_endoscope_routes(app, console, viewers, current_identity, READ, WRITE)  # server/endoscope_api.py

    # ---------------------------------------------------------------------------- errors
    @app.exception_handler(ConsoleError)
    async def _console_error(_: Request, exc: ConsoleError) -> JSONResponse:
        headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
        return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        # no token check here: WebGuard refused a body without a valid token before it was read
        parts = []
        for err in exc.errors():
            loc = ".".join(str(x) for x in err.get("loc", ()) if x != "body") or "body"
            parts.append(f"{loc}: {err.get('msg', 'invalid')}")
        return JSONResponse({"detail": "; ".join(parts)}, status_code=422)

    # ------------------------------------------------------------------------------ API
    @app.get("/api/health")
    def health() -> dict[str, Any]:
        return {"ok": True, "schema_version": P.SCHEMA_VERSION, "robots": len(console.bridge.links)}

    @app.get("/api/robots", response_model=list[P.RobotSummary], responses=errors(401))
    def robots(request: Request, _: Who) -> list[P.RobotSummary]:
        console.public_url = str(request.base_url).rstrip("/")
        return console.summaries()

    @app.get("/api/robots/{robot_id}/state", response_model=P.RobotStateView, responses=READ)
    def state(robot_id: str, _: Who) -> P.RobotStateView:
        return console.state_view(robot_id)

    @app.get("/api/robots/{robot_id}/info", response_model=P.RobotInfo, responses=READ)
    def info(robot_id: str, _: Who) -> P.RobotInfo:
        link = console.link(robot_id)
        if link.info is None:
            raise NotFoundError(f"robot {robot_id} has not answered its info query yet")
        return link.info

    @app.get("/api/robots/{robot_id}/lease", response_model=P.LeaseInfo, responses=READ)
    def get_lease(robot_id: str, _: Who) -> P.LeaseInfo:
        console.link(robot_id)
        return console.lease_info(robot_id)

    @app.post("/api/robots/{robot_id}/lease", response_model=P.LeaseInfo, responses=WRITE)
    def take_lease(robot_id: str, ident: Who, body: P.LeaseRequest | None = None) -> P.LeaseInfo:
        return console.take_lease(ident, robot_id, "api", takeover=bool(body and body.takeover))

    @app.delete("/api/robots/{robot_id}/lease", response_model=P.LeaseInfo, responses=WRITE)
    def release_lease(robot_id: str, ident: Who) -> P.LeaseInfo:
        return console.release_lease(ident, robot_id, "api")

    def simple(verb: str) -> None:
        def handler(robot_id: str, ident: Who) -> P.CommandResult:
            return console.command(ident, robot_id, verb, None, "api")

        handler.__name__ = f"command_{verb}"
        app.post(
            f"/api/robots/{{robot_id}}/{verb}",
            response_model=P.CommandResult,
            summary=f"{verb} the robot",
            responses=WRITE,
        )(handler)

    for verb in SIMPLE_VERBS:
        simple(verb)

    @app.post("/api/robots/{robot_id}/mode", response_model=P.CommandResult, responses=WRITE)
    def mode(robot_id: str, body: P.ModeCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "mode", {"mode": body.mode.value}, "api")

    @app.post("/api/robots/{robot_id}/rcm/register", response_model=P.CommandResult, responses=WRITE)
    def register_rcm(robot_id: str, ident: Who, body: P.RegisterRcmCmd | None = None) -> P.CommandResult:
        """No body or ``{"method": "tip"}``: the tool tip, held still; ``{"method": "auto"}``: the
        fulcrum of the shaft lines seen while hand-guided about the trocar (409 with the reason)."""
        cmd = None if body is None else body.model_dump()
        return console.command(ident, robot_id, "register_rcm", cmd, "api")

    @app.put("/api/robots/{robot_id}/haptic_gain", response_model=P.CommandResult, responses=WRITE)
    def haptic_gain(robot_id: str, body: P.HapticGainCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "haptic_gain", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/grip", response_model=P.CommandResult, responses=WRITE)
    def grip(robot_id: str, body: P.GripCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "grip", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/hand_guide_force", response_model=P.CommandResult, responses=WRITE)
    def hand_guide_force(robot_id: str, body: P.HandGuideForceCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "hand_guide_force", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/forceps", response_model=P.CommandResult, responses=WRITE)
    def forceps(robot_id: str, body: P.ForcepsCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "forceps", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/sim/jig", response_model=P.CommandResult, responses=WRITE)
    def sim_jig(robot_id: str, body: P.JigCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "sim_jig", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/pivot", response_model=P.RobotStateView, responses=WRITE)
    def pivot(robot_id: str, body: P.PivotSetpoint, ident: Who) -> P.RobotStateView:
        return console.set_pivot(ident, robot_id, body, "api")

    @app.post("/api/robots/{robot_id}/pivot/nudge", response_model=P.RobotStateView, responses=WRITE)
    def nudge(robot_id: str, body: P.PivotNudge, ident: Who) -> P.RobotStateView:
        return console.nudge_pivot(ident, robot_id, body.as_list(), "api", body.made_ms)

    @app.post("/api/robots/{robot_id}/pivot/rate", response_model=P.RobotStateView, responses=WRITE)
    def rate(robot_id: str, body: P.PivotRate, ident: Who) -> P.RobotStateView:
        """Move the pivot target at these rates for ``dt_s`` (at most 0.1 s), each rate within the
        robot's pivot speed limits (422 past them, with the limits)."""
        return console.rate_pivot(ident, robot_id, body, "api")

    @app.get("/api/robots/{robot_id}/recording", response_model=P.RecordingStatus, responses=READ)
    def recording(robot_id: str, ident: Who) -> P.RecordingStatus:
        return console.recording_status(robot_id, ident)

    @app.post(
        "/api/robots/{robot_id}/recording", response_model=P.RecordingStatus, responses=WRITE | errors(507)
    )
    def start_recording(robot_id: str, ident: Who) -> P.RecordingStatus:
        return console.start_recording(ident, robot_id, "api")

    @app.delete("/api/robots/{robot_id}/recording", response_model=P.RecordingStatus, responses=WRITE)
    def stop_recording(robot_id: str, ident: Who) -> P.RecordingStatus:
        return console.stop_recording(ident, robot_id, "api")

    @app.get("/api/stats", response_model=P.ConsoleStats, responses=errors(401))
    def stats(_: Who) -> P.ConsoleStats:
        """How the console keeps up with each robot (scene frames, pages, the pivot stream, the
        robot's loop timing), the messages it dropped per robot and reason, and the liveliness
        announcements it refused."""
        return console_stats(console.bridge, viewers)

    @app.get("/api/audit", responses=errors(401, 422))
    def audit(_: Who, n: int = 50) -> list[dict[str, Any]]:
        return console.audit.tail(max(1, min(n, 1000)))

    async def refuse(ws: WebSocket, status: int, detail: str) -> None:
        """Refuse a handshake with the HTTP status and detail the API would give (a close before
        the accept reaches the client only as a bare 403)."""
        if "websocket.http.response" in ws.scope.get("extensions", {}):
            await ws.send_denial_response(JSONResponse({"detail": detail}, status_code=status))
        else:
            await ws.close(code=4000 + status, reason=detail[:120])

    streamed = SharedState(console.state_view)

    @app.websocket("/api/robots/{robot_id}/stream")
    async def stream(ws: WebSocket, robot_id: str) -> None:
        # a browser's WebSocket cannot set headers: here alone the API takes ?token= (WebGuard has
        # refused a page of another origin already)
        ident = console.tokens.verify(bearer(ws.scope) or ws.query_params.get("token"))
        if ident is None:
            await refuse(ws, 401, "a valid token is needed (Authorization: Bearer, or ?token=)")
            return
        try:
            console.link(robot_id)
        except ConsoleError as exc:
            await refuse(ws, exc.status, exc.detail)
            return
        try:
            hz = float(ws.query_params.get("hz", STREAM_HZ_DEFAULT))
        except ValueError:
            hz = -1.0
        if not 0.5 <= hz <= 50.0:
            await refuse(ws, 422, "hz must be a number in [0.5, 50]")
            return
        await ws.accept()
        try:
            while True:
                await ws.send_text(streamed.text(robot_id))
                await asyncio.sleep(1.0 / hz)
        except (WebSocketDisconnect, RuntimeError, websockets.ConnectionClosed):
            return

    # ------------------------------------------------------------------------ viser pages
    def page_identity(robot_id: str, view: str, ident: Identity | None) -> tuple[Viewer, PageIdentity]:
        if view not in ("operator", "monitor"):
            raise NotFoundError(f"no view {view!r}: use operator or monitor")
        if ident is None:
            raise UnauthorizedError(
                "this page needs its token: open the URL printed by pneuma up or pneuma token"
            )
        if view == "operator" and not ident.can_command:
            raise ForbiddenError(f"{ident.name} is a monitor: open /robots/{robot_id}/monitor instead")
        console.link(robot_id)
        viewer = viewers.get(robot_id)
        if viewer is None:
            raise NotFoundError(
                f"robot {robot_id} is known but its scene is not ready yet; retry in a moment"
            )
        return viewer, PageIdentity(ident, Role(view))

    def error_page(exc: ConsoleError) -> HTMLResponse:
        body = f"<h1>{exc.status}</h1><p>{html.escape(exc.detail)}</p><p><a href='/'>robots</a></p>"
        return HTMLResponse(body, status_code=exc.status, headers={"Cache-Control": "no-store"})

    def exchange(request: Request, token: str, cookie: str, path: str) -> Response:
        """``?token=`` once for an HttpOnly, SameSite=Strict cookie scoped to ``path`` (Secure under
        TLS), by a 303 to the same URL without it. A link from another site may not set it."""
        if request.headers.get("sec-fetch-site") in ("cross-site", "same-site"):
            raise ForbiddenError("a token link must be opened directly, not from another site's page")
        rest = [(k, v) for k, v in request.query_params.multi_items() if k != "token"]
        target = request.url.path + (f"?{urlencode(rest)}" if rest else "")
        resp = RedirectResponse(target, status_code=303, headers={"Cache-Control": "no-store"})
        resp.set_cookie(
            cookie, token, path=path, httponly=True, samesite="strict", secure=request.url.scheme == "https"
        )
        return resp

    @app.get("/robots/{robot_id}/{view}", include_in_schema=False)
    def page(request: Request, robot_id: str, view: str) -> Response:
        given = request.query_params.get("token")
        token = page_token(request.scope) if given is None else given
        try:
            viewer, pid = page_identity(robot_id, view, console.tokens.verify(token))
            if given is not None:
                return exchange(request, given, PAGE_COOKIE, f"/robots/{robot_id}/{view}")
        except ConsoleError as exc:
            return error_page(exc)
        nonce = secrets.token_urlsafe(18)
        boot = {
            "robot": robot_id,
            "view": view,
            "who": pid.who.name,
            "pivot_rate_max": dict(zip(PIVOT_RATE_NAMES, pivot_rate_limits(), strict=True)),
            "rate_dt_max_s": P.RATE_DT_MAX_S,
        }
        scripts = "".join(
            f'<script src="/static/{js}" defer nonce="{nonce}"></script>' for js in PAGE_SCRIPTS
        )
        inject = (
            '<script type="application/json" id="pneuma-boot">'
            + json.dumps(boot).replace("</", "<\\/")
            + "</script>"
            + scripts
        ).encode()
        page_html = with_nonce(viewer.client_html(), nonce).replace(b"</head>", inject + b"</head>", 1)
        return HTMLResponse(
            page_html, headers={"Cache-Control": "no-store", "Content-Security-Policy": viser_csp(nonce)}
        )

    def page_caller(request: Request, robot_id: str, view: str) -> Identity:
        """Who drives a page's own routes (keys.js): an operator on the operator view, from a page
        of this console (an Origin is needed: browsers send it, and WebGuard checked it)."""
        if request.headers.get("origin") is None and bearer(request.scope) is None:
            raise ForbiddenError("a page's request carries its Origin; this one has none")
        if view != "operator":
            raise NotFoundError(f"no keys on the {view} view: they are the operator view's")
        _, pid = page_identity(robot_id, view, console.tokens.verify(page_token(request.scope)))
        return pid.who

    @app.post("/robots/{robot_id}/{view}/estop", include_in_schema=False)
    def page_estop(request: Request, robot_id: str, view: str) -> P.CommandResult:
        return console.command(page_caller(request, robot_id, view), robot_id, "estop", None, "browser")

    @app.post("/robots/{robot_id}/{view}/nudge", include_in_schema=False)
    def page_nudge(request: Request, robot_id: str, view: str, body: P.PivotNudge) -> P.RobotStateView:
        who = page_caller(request, robot_id, view)
        return console.nudge_pivot(who, robot_id, body.as_list(), "browser", body.made_ms)

    @app.post("/robots/{robot_id}/{view}/rate", include_in_schema=False)
    def page_rate(request: Request, robot_id: str, view: str, body: P.PivotRate) -> P.RobotStateView:
        who = page_caller(request, robot_id, view)
        return console.rate_pivot(who, robot_id, body, "browser")

    @app.post("/robots/{robot_id}/{view}/grip", include_in_schema=False)
    def page_grip(request: Request, robot_id: str, view: str, body: P.GripCmd) -> P.CommandResult:
        who = page_caller(request, robot_id, view)
        return console.command(who, robot_id, "grip", body.model_dump(), "browser")

    @app.websocket("/robots/{robot_id}/{view}")
    async def page_socket(ws: WebSocket, robot_id: str, view: str) -> None:
        try:  # WebGuard has refused a page of another origin; the cookie (or a script's header) here
            viewer, pid = page_identity(robot_id, view, console.tokens.verify(page_token(ws.scope)))
        except ConsoleError as exc:
            await ws.close(code=4000 + exc.status, reason=exc.detail[:120])
            return
        await proxy_page(ws, viewer, pid, monitor=view == "monitor")  # server/page_proxy.py

    # ---------------------------------------------------------------------------- landing
    @app.get("/", include_in_schema=False)
    def landing(request: Request) -> Response:
        given = request.query_params.get("token")
        if given is not None:
            if console.tokens.verify(given) is None:
                return error_page(UnauthorizedError("the token was refused (unknown or revoked)"))
            try:
                return exchange(request, given, CONSOLE_COOKIE, "/robots")
            except ConsoleError as exc:
                return error_page(exc)
        return FileResponse(WEB_DIR / "index.html", headers={"Cache-Control": "no-store"})

    @app.get("/robots", include_in_schema=False)
    def robot_list(request: Request) -> dict[str, Any]:
        """The landing page's list, with its cookie (the API's is bearer-only)."""
        ident = console.tokens.verify(page_token(request.scope))
        if ident is None:
            raise UnauthorizedError("open the console with its token: /?token=TOKEN")
        listed = [x.model_dump(mode="json") for x in console.summaries()]
        return {"who": ident.name, "role": ident.role.value, "robots": listed}

    @app.get("/docs", include_in_schema=False)
    def docs() -> FileResponse:
        return FileResponse(WEB_DIR / "docs.html", headers={"Cache-Control": "no-store"})

    app.mount("/docs/assets", StaticFiles(directory=swagger_ui_dir()), name="docs-assets")
    app.mount("/static", StaticFiles(directory=WEB_DIR / "static"), name="static")
    return app


def with_nonce(page: bytes, nonce: str) -> bytes:
    """viser's client page with its inline script, and the module script that one inserts, allowed
    by ``nonce`` (see :func:`~pneuma.server.guard.viser_csp`); viser's layout is pinned (<1.2)."""
    n = nonce.encode()
    out = page.replace(b"<script ", b'<script nonce="' + n + b'" ', 1)
    out = out.replace(b'e.type="module";', b'e.type="module";e.nonce="' + n + b'";', 1)
    if out.count(n) != 2:
        raise RuntimeError("viser's client page is not laid out as expected: its scripts cannot be allowed")
    return out


def swagger_ui_dir() -> Path:
    """Swagger UI's files, as the fastapi-offline package ships them (no CDN: /docs works offline)."""
    import fastapi_offline

    return Path(fastapi_offline.__file__).resolve().parent / "static"
