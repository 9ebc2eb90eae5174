"""Pages and streams for ``pneuma bench console --monitors N``: real WebSocket clients of the console.

A :class:`PageClient` opens a viser page's WebSocket through the console's public port
(``/robots/<id>/monitor`` or ``/operator``, the page token in the bearer header, viser's subprotocol)
and speaks viser's wire protocol as the browser's client does: it announces its camera (viser counts
a client as connected from its first camera message) and reads every message window the console
sends (``[8 B msgpack size][8 B compressed size][zstd msgpack][binary buffers]``), counting the
windows that move the scene (a node's pose set: the arm's links move every frame while it moves).
It draws nothing, so it measures what the console sends a page, not a browser's speed.

Run as ``python -m pneuma.server.page_load`` by the bench, in a process of its own (its clients must
not share the interpreter of the operator's timed requests): it prints ``ready`` once every client is
connected, then after ``--seconds`` one JSON line with each page's scene updates per second.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import msgspec.msgpack
import viser
import websockets
import zstandard

SCENE_MOVES = (b"SetOrientationMessage", b"SetPositionMessage")
"""The message types that move a scene node (their names are in each window's msgpack)."""
CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.95, 0.05, 0.35),
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 480,
    "image_width": 640,
    "look_at": (0.0, 0.5, -0.15),
    "up_direction": (0.0, 0.0, 1.0),
}


def inflate(window: bytes, zstd: zstandard.ZstdDecompressor) -> bytes:
    """One of viser's message windows, decompressed: its msgpack (the 16-byte header gives the
    sizes)."""
    size = int.from_bytes(window[0:8], "little")
    csize = int.from_bytes(window[8:16], "little")
    return bytes(zstd.decompress(window[16 : 16 + csize], max_output_size=size))


def scene_moves(window: bytes, zstd: zstandard.ZstdDecompressor) -> bool:
    """Whether one of viser's message windows sets a scene node's pose."""
    inner = inflate(window, zstd)
    return any(m in inner for m in SCENE_MOVES)


def decode_window(window: bytes) -> list[dict[str, Any]]:
    """The messages of one window, as dicts (for tests; binary buffers left as placeholders)."""
    inner = inflate(window, zstandard.ZstdDecompressor())
    return list(msgspec.msgpack.decode(inner)["messages"])


@dataclass
class PageClient:
    """One viser page's WebSocket, counting the windows that move the scene."""

    url: str
    token: str
    read_delay_s: float = 0.0
    """A pause before each read (a slow page: its socket buffers fill and it falls behind)."""
    windows: int = 0
    moves: list[float] = field(default_factory=list)
    """The monotonic time of each window that moved the scene."""
    bytes_in: int = 0
    error: str = ""

    async def run(self, connected: asyncio.Event, stop: asyncio.Event) -> None:
        zstd = zstandard.ZstdDecompressor()
        try:
            async with websockets.connect(
                self.url,
                subprotocols=[websockets.Subprotocol(f"viser-v{viser.__version__}")],
                additional_headers={"Authorization": f"Bearer {self.token}"},
                max_size=None,
                open_timeout=30,  # permessage-deflate offered, as a browser does
            ) as ws:
                await ws.send(msgspec.msgpack.encode(CAMERA))
                connected.set()
                while not stop.is_set():
                    if self.read_delay_s:
                        await asyncio.sleep(self.read_delay_s)
                    try:
                        msg = await asyncio.wait_for(ws.recv(), timeout=1.0)
                    except TimeoutError:
                        continue
                    if isinstance(msg, bytes):
                        self.windows += 1
                        self.bytes_in += len(msg)
                        if scene_moves(msg, zstd):
                            self.moves.append(time.monotonic())
        except (OSError, websockets.WebSocketException) as exc:
            self.error = repr(exc)
            connected.set()

    def rate_hz(self, t0: float, t1: float) -> float:
        """Scene updates per second received in [t0, t1]."""
        return sum(1 for t in self.moves if t0 <= t <= t1) / max(1e-9, t1 - t0)


async def _stream(
    url: str, token: str, connected: asyncio.Event, stop: asyncio.Event, count: list[int]
) -> None:
    """One API state stream (``/api/robots/<id>/stream``), read as fast as it comes."""
    try:
        async with websockets.connect(url, additional_headers={"Authorization": f"Bearer {token}"}) as ws:
            connected.set()
            while not stop.is_set():
                try:
                    await asyncio.wait_for(ws.recv(), timeout=1.0)
                    count[0] += 1
                except TimeoutError:
                    continue
    except (OSError, websockets.WebSocketException):
        connected.set()


async def load(
    base_ws: str,
    token: str,
    robot: str,
    monitors: int,
    streams: int,
    seconds: float,
    operator: bool,
    out: Any,
) -> dict[str, Any]:
    """``monitors`` monitor pages, ``streams`` API streams at 20 Hz and (``operator``) one operator page
    for ``seconds`` once all are connected; each page's scene updates per second."""
    stop = asyncio.Event()
    pages = [PageClient(f"{base_ws}/robots/{robot}/monitor", token) for _ in range(monitors)]
    op = PageClient(f"{base_ws}/robots/{robot}/operator", token) if operator else None
    clients = [*pages, *([op] if op is not None else [])]
    events = [asyncio.Event() for _ in clients]
    tasks = [asyncio.create_task(c.run(e, stop)) for c, e in zip(clients, events, strict=True)]
    counts = [[0] for _ in range(streams)]
    s_events = [asyncio.Event() for _ in range(streams)]
    url = f"{base_ws}/api/robots/{robot}/stream?hz=20"
    tasks += [
        asyncio.create_task(_stream(url, token, e, stop, c)) for e, c in zip(s_events, counts, strict=True)
    ]
    for e in [*events, *s_events]:
        await asyncio.wait_for(e.wait(), timeout=120)
    await asyncio.sleep(2.0)  # each page's first state (the whole scene) is in
    out("ready")
    t0 = time.monotonic()
    await asyncio.sleep(seconds)
    t1 = time.monotonic()
    stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)
    return {
        "monitor_hz": [p.rate_hz(t0, t1) for p in pages],
        "operator_hz": None if op is None else op.rate_hz(t0, t1),
        "stream_hz": [c[0] / (t1 - t0) for c in counts],
        "errors": [c.error for c in clients if c.error],
        "monitor_kib_s": [p.bytes_in / 1024 / (t1 - t0) for p in pages],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pneuma.server.page_load")
    p.add_argument("--ws", required=True, help="the console's WebSocket base, ws://127.0.0.1:PORT")
    p.add_argument("--token", required=True)
    p.add_argument("--robot", default="arm1")
    p.add_argument("--monitors", type=int, default=0)
    p.add_argument("--streams", type=int, default=0)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--operator", action="store_true", help="also one operator page")
    a = p.parse_args(argv)

    def say(s: str) -> None:
        print(s, flush=True)

    r = asyncio.run(load(a.ws, a.token, a.robot, a.monitors, a.streams, a.seconds, a.operator, say))
    print(json.dumps(r), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
