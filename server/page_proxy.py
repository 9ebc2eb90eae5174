"""A viser page's WebSocket, proxied to its robot's viser server: the console's own route (its
token, its Origin checked by :class:`~pneuma.server.guard.WebGuard`) in front of the viser server on
loopback. A monitor page's shared scene comes from the fan-out (:mod:`pneuma.server.fanout`)."""

from __future__ import annotations

import asyncio
import contextlib

import websockets
from fastapi import WebSocket, WebSocketDisconnect
from pneuma.server.fanout import FANOUT_PATH
from pneuma.server.viewer import PageIdentity, Viewer


async def proxy_page(ws: WebSocket, viewer: Viewer, pid: PageIdentity, monitor: bool) -> None:
    """Accept ``ws`` (a viser client: a ``viser-v*`` subprotocol) and relay it both ways to
    ``viewer``'s server as the page ``pid`` expects, until either side closes."""
    offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
    if not offered:
        await ws.close(code=4400, reason="not a viser client (no viser-v* subprotocol)")
        return
    nonce = viewer.expect(pid)
    fanout = viewer.fanout if monitor else None  # the shared scene from the fan-out
    try:
        upstream = await websockets.connect(
            f"ws://127.0.0.1:{viewer.port}{FANOUT_PATH if fanout else '/pneuma/'}{nonce}",
            subprotocols=[websockets.Subprotocol(offered[0])],
            max_size=None,
            compression=None,
            open_timeout=5,
        )
    except (OSError, websockets.WebSocketException, TimeoutError) as exc:
        await ws.close(code=1011, reason=f"scene unavailable: {exc}"[:120])
        return
    await ws.accept(subprotocol=upstream.subprotocol)
    sending = asyncio.Lock()

    async def down() -> None:
        async for msg in upstream:
            async with sending:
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
    if fanout is not None:
        tasks.append(asyncio.create_task(fanout.feed(ws, sending)))
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await ws.close()
