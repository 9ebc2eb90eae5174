"""The console's one public port: the HTTP API, the viser pages behind their token check, the landing page.

Routes
------
``/``                                 landing page (``web/index.html``): the robots, with links to their views
``/static/...``                        its assets
``/robots/{id}/operator|monitor``      the viser client page (token in ``?token=``, then a cookie scoped to
                                       the page) and, on the same path, its WebSocket, proxied to the robot's
                                       viser server on loopback with viser's subprotocol forwarded
``/api/...``                           the HTTP API (OpenAPI at ``/openapi.json``), ``Authorization: Bearer``
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import json
from pathlib import Path
from typing import Annotated, Any

import websockets
from fastapi import Depends, FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.server.access.tokens import Identity, Role
from pneuma.server.console import Console, ConsoleError, ForbiddenError, NotFoundError
from pneuma.server.viewer import PageIdentity, Viewer

WEB_DIR = Path(__file__).resolve().parent.parent / "web"
COOKIE = "pneuma_token"
STREAM_HZ_DEFAULT = 20.0
SIMPLE_VERBS = ("enable", "disable", "pause", "resume", "estop", "home")


class UnauthorizedError(ConsoleError):
    status = 401


def token_from(headers: Any, query: Any, cookies: Any) -> str | None:
    auth = headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return str(auth[7:].strip())
    return query.get("token") or cookies.get(COOKIE)


def current_identity(request: Request) -> Identity:
    """The caller, from ``Authorization: Bearer TOKEN`` (or ``?token=``); 401 without a valid one."""
    console: Console = request.app.state.console
    ident = console.tokens.verify(token_from(request.headers, request.query_params, {}))
    if ident is None:
        raise UnauthorizedError(
            "a valid token is needed: Authorization: Bearer TOKEN (pneuma token --role ...)"
        )
    return ident


Who = Annotated[Identity, Depends(current_identity)]


def create_app(console: Console, viewers: dict[str, Viewer]) -> FastAPI:
    app = FastAPI(
        title="Pneuma console API",
        version=str(P.SCHEMA_VERSION),
        description=(
            "Commands and state of the robots the console bridges. Every route but /api/health needs "
            "`Authorization: Bearer TOKEN` (`pneuma token --role operator|monitor`). Commands need the "
            "operator role and the robot's control lease (except estop). 401: no or bad token; 403: a "
            "monitor's command; 404: unknown robot; 409: the lease is someone else's, or the robot "
            "refused (the reason is in `detail`); 422: malformed input."
        ),
    )

    app.state.console = console

    # ---------------------------------------------------------------------------- errors
    @app.exception_handler(ConsoleError)
    async def _console_error(_: Request, exc: ConsoleError) -> JSONResponse:
        headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
        return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        if request.url.path.startswith("/api/") and request.url.path != "/api/health":
            try:  # a body is parsed before the token is checked: without a valid one, 401 still
                current_identity(request)
            except UnauthorizedError as unauthorized:
                return await _console_error(request, unauthorized)
        parts = []
        for err in exc.errors():
            loc = ".".join(str(x) for x in err.get("loc", ()) if x != "body") or "body"
            parts.append(f"{loc}: {err.get('msg', 'invalid')}")
        return JSONResponse({"detail": "; ".join(parts)}, status_code=422)

    # ------------------------------------------------------------------------------ API
    @app.get("/api/health")
    def health() -> dict[str, Any]:
        return {"ok": True, "schema_version": P.SCHEMA_VERSION, "robots": len(console.bridge.links)}

    @app.get("/api/robots", response_model=list[P.RobotSummary])
    def robots(request: Request, _: Who) -> list[P.RobotSummary]:
        console.public_url = str(request.base_url).rstrip("/")
        return console.summaries()

    @app.get("/api/robots/{robot_id}/state", response_model=P.RobotStateView)
    def state(robot_id: str, _: Who) -> P.RobotStateView:
        return console.state_view(robot_id)

    @app.get("/api/robots/{robot_id}/info", response_model=P.RobotInfo)
    def info(robot_id: str, _: Who) -> P.RobotInfo:
        link = console.link(robot_id)
        if link.info is None:
            raise NotFoundError(f"robot {robot_id} has not answered its info query yet")
        return link.info

    @app.get("/api/robots/{robot_id}/lease", response_model=P.LeaseInfo)
    def get_lease(robot_id: str, _: Who) -> P.LeaseInfo:
        console.link(robot_id)
        return console.lease_info(robot_id)

    @app.post("/api/robots/{robot_id}/lease", response_model=P.LeaseInfo)
    def take_lease(robot_id: str, ident: Who, body: P.LeaseRequest | None = None) -> P.LeaseInfo:
        return console.take_lease(ident, robot_id, "api", takeover=bool(body and body.takeover))

    @app.delete("/api/robots/{robot_id}/lease", response_model=P.LeaseInfo)
    def release_lease(robot_id: str, ident: Who) -> P.LeaseInfo:
        return console.release_lease(ident, robot_id, "api")

    def simple(verb: str) -> None:
        def handler(robot_id: str, ident: Who) -> P.CommandResult:
            return console.command(ident, robot_id, verb, None, "api")

        handler.__name__ = f"command_{verb}"
        app.post(
            f"/api/robots/{{robot_id}}/{verb}", response_model=P.CommandResult, summary=f"{verb} the robot"
        )(handler)

    for verb in SIMPLE_VERBS:
        simple(verb)

    @app.post("/api/robots/{robot_id}/mode", response_model=P.CommandResult)
    def mode(robot_id: str, body: P.ModeCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "mode", {"mode": body.mode.value}, "api")

    @app.post("/api/robots/{robot_id}/rcm/register", response_model=P.CommandResult)
    def register_rcm(robot_id: str, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "register_rcm", None, "api")

    @app.put("/api/robots/{robot_id}/haptic_gain", response_model=P.CommandResult)
    def haptic_gain(robot_id: str, body: P.HapticGainCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "haptic_gain", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/grip", response_model=P.CommandResult)
    def grip(robot_id: str, body: P.GripCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "grip", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/hand_guide_force", response_model=P.CommandResult)
    def hand_guide_force(robot_id: str, body: P.HandGuideForceCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "hand_guide_force", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/forceps", response_model=P.CommandResult)
    def forceps(robot_id: str, body: P.ForcepsCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "forceps", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/sim/jig", response_model=P.CommandResult)
    def sim_jig(robot_id: str, body: P.JigCmd, ident: Who) -> P.CommandResult:
        return console.command(ident, robot_id, "sim_jig", body.model_dump(), "api")

    @app.put("/api/robots/{robot_id}/pivot", response_model=P.RobotStateView)
    def pivot(robot_id: str, body: P.PivotSetpoint, ident: Who) -> P.RobotStateView:
        return console.set_pivot(ident, robot_id, body, "api")

    @app.post("/api/robots/{robot_id}/pivot/nudge", response_model=P.RobotStateView)
    def nudge(robot_id: str, body: P.PivotNudge, ident: Who) -> P.RobotStateView:
        return console.nudge_pivot(ident, robot_id, body.as_list(), "api")

    @app.get("/api/robots/{robot_id}/recording", response_model=P.RecordingStatus)
    def recording(robot_id: str, _: Who) -> P.RecordingStatus:
        return console.recording_status(robot_id)

    @app.post("/api/robots/{robot_id}/recording", response_model=P.RecordingStatus)
    def start_recording(robot_id: str, ident: Who) -> P.RecordingStatus:
        return console.start_recording(ident, robot_id, "api")

    @app.delete("/api/robots/{robot_id}/recording", response_model=P.RecordingStatus)
    def stop_recording(robot_id: str, ident: Who) -> P.RecordingStatus:
        return console.stop_recording(ident, robot_id, "api")

    @app.get("/api/stats")
    def stats(_: Who) -> dict[str, Any]:
        """How the console keeps up: scene frames, pages, the pivot stream, the robot's loop timing."""
        out: dict[str, Any] = {}
        for rid, link in console.bridge.links.items():
            viewer = viewers.get(rid)
            timing = link.latest(P.TIMING, P.Timing)
            out[rid] = {
                "scene_frames": None if viewer is None else viewer.scene.frames_sent,
                "plot_frames": None if viewer is None else viewer.scene.plot_frames_sent,
                "pages": None if viewer is None else len(viewer.pages),
                "stream_max_gap_s": link.stream_max_gap_s,
                "robot_timing": None if timing is None else timing.model_dump(),
            }
        return out

    @app.get("/api/audit")
    def audit(_: Who, n: int = 50) -> list[dict[str, Any]]:
        return console.audit.tail(max(1, min(n, 1000)))

    async def refuse(ws: WebSocket, status: int, detail: str) -> None:
        """Refuse a handshake with the HTTP status and detail the API would give (a close before
        the accept reaches the client only as a bare 403)."""
        if "websocket.http.response" in ws.scope.get("extensions", {}):
            await ws.send_denial_response(JSONResponse({"detail": detail}, status_code=status))
        else:
            await ws.close(code=4000 + status, reason=detail[:120])

    @app.websocket("/api/robots/{robot_id}/stream")
    async def stream(ws: WebSocket, robot_id: str) -> None:
        ident = console.tokens.verify(token_from(ws.headers, ws.query_params, {}))
        if ident is None:
            await refuse(ws, 401, "a valid token is needed (?token= or Authorization: Bearer)")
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
                view = console.state_view(robot_id)
                await ws.send_text(view.to_json())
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

    @app.get("/robots/{robot_id}/{view}", include_in_schema=False)
    def page(request: Request, robot_id: str, view: str) -> Response:
        token = token_from(request.headers, request.query_params, request.cookies)
        try:
            viewer, pid = page_identity(robot_id, view, console.tokens.verify(token))
        except ConsoleError as exc:
            body = f"<h1>{exc.status}</h1><p>{html.escape(exc.detail)}</p><p><a href='/'>robots</a></p>"
            return HTMLResponse(body, status_code=exc.status)
        boot = {
            "robot": robot_id,
            "view": view,
            "who": pid.who.name,
            "token": token if pid.who.can_command and view == "operator" else None,
        }
        inject = (
            "<script>window.PNEUMA=" + json.dumps(boot).replace("</", "<\\/") + ";</script>"
            '<script src="/static/keys.js" defer></script>'
        ).encode()
        page_html = viewer.client_html().replace(b"</head>", inject + b"</head>", 1)
        resp = HTMLResponse(page_html)
        resp.headers["Cache-Control"] = "no-store"
        resp.set_cookie(
            COOKIE, token or "", httponly=True, samesite="strict", path=f"/robots/{robot_id}/{view}"
        )
        return resp

    @app.websocket("/robots/{robot_id}/{view}")
    async def page_socket(ws: WebSocket, robot_id: str, view: str) -> None:
        token = token_from(ws.headers, ws.query_params, ws.cookies)
        try:
            viewer, pid = page_identity(robot_id, view, console.tokens.verify(token))
        except ConsoleError as exc:
            await ws.close(code=4000 + exc.status, reason=exc.detail[:120])
            return
        offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
        if not offered:
            await ws.close(code=4400, reason="not a viser client (no viser-v* subprotocol)")
            return
        nonce = viewer.expect(pid)
        try:
            upstream = await websockets.connect(
                f"ws://127.0.0.1:{viewer.port}/pneuma/{nonce}",
                subprotocols=[websockets.Subprotocol(offered[0])],
                max_size=None,
                compression=None,
                open_timeout=5,
            )
        except (OSError, websockets.WebSocketException, TimeoutError) as exc:
            await ws.close(code=1011, reason=f"scene unavailable: {exc}"[:120])
            return
        await ws.accept(subprotocol=upstream.subprotocol)

        async def down() -> None:
            async for msg in upstream:
                if isinstance(msg, bytes):
                    await ws.send_bytes(msg)
                else:
                    await ws.send_text(msg)

        async def up() -> None:
            while True:
                msg = await ws.receive()
                if msg["type"] == "websocket.disconnect":
                    return
                if msg.get("bytes") is not None:
                    await upstream.send(msg["bytes"])
                elif msg.get("text") is not None:
                    await upstream.send(msg["text"])

        tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            await upstream.close()
            with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                await ws.close()

    # ---------------------------------------------------------------------------- landing
    @app.get("/", include_in_schema=False)
    def landing() -> FileResponse:
        return FileResponse(WEB_DIR / "index.html", headers={"Cache-Control": "no-store"})

    app.mount("/static", StaticFiles(directory=WEB_DIR / "static"), name="static")
    return app
