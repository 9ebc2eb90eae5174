"""The monitor pages' fan-out: the shared scene serialised once per frame, sent to every page.

viser serialises its shared (broadcast) messages for each client on its own: each connection runs a
window generator over the broadcast buffer, then msgpack and zstd (``viser/infra/_infra.py``,
``_message_producer``); the console's proxy then receives and sends each window again per page. With
fifty monitor pages that took all the host had (docs/console.md, "Fan-out"). For a monitor page
instead:

- viser's broadcast producer is not run for its connection (:func:`install`): that connection carries
  only the page's own messages (its view buttons, its camera, notifications) through the proxy, and
  what the page sends reaches viser as before;
- one *tap* per robot, in viser's event loop, reads the broadcast buffer as a client would and
  serialises each window once (:class:`Tap`); the console sends those bytes as they are to every
  monitor page that has everything before them: per page, only the send;
- a page whose last send has not gone out (a slow page, a stalled socket) is skipped; once it can
  take more it gets one window of what changed since what it has, read from viser's persistent
  buffer (the newest message per key): skipped to the latest frame, nothing queued for it, and no
  other page waits for it (each page has its own sender);
- a page that joins gets the whole shared state in one window, then viser's end-of-replay marker.

The tap runs while a monitor page is open. With no page at all viser has no client and the scene
computes nothing (server/scene.py).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import msgspec.msgpack
import viser
import viser._messages as vm
import viser.infra._infra as infra
import zstandard
from starlette.websockets import WebSocket, WebSocketDisconnect

FANOUT_PATH = "/pneuma/fanout/"
"""The proxy's upstream path for a monitor page (then its nonce): viser runs no broadcast for it."""
SEND_TIMEOUT_S = 30.0
"""A page whose one send has not gone out in this long is closed (a socket stalled for good)."""

_original_producer = infra._message_producer
_install_lock = threading.Lock()
_fanout_clients: dict[int, set[int]] = {}
"""id() of a viser server's broadcast buffer -> its fan-out connections' client ids."""


def install() -> None:
    """Let viser skip the broadcast producer of fan-out connections (once per process). viser's
    connection handler calls the module's ``_message_producer`` (viser pinned <1.2 in pyproject)."""
    with _install_lock:
        if infra._message_producer is not _original_producer:
            return

        async def producer(websocket: Any, buffer: Any, client_id: int, *args: Any, **kw: Any) -> None:
            if client_id in _fanout_clients.get(id(buffer), ()):
                await asyncio.Event().wait()  # the page's shared state comes from the tap
                return
            await _original_producer(websocket, buffer, client_id, *args, **kw)

        infra._message_producer = producer


def encode(messages: Sequence[infra.Message]) -> bytes:
    """One window as viser's client reads it (the layout of viser's ``_message_producer``)."""
    bufs: list[memoryview] = []
    body = tuple(m.as_serializable_dict(bufs) for m in messages)
    inner = msgspec.msgpack.encode(
        {
            "messages": body,
            "timestampSec": time.perf_counter(),
            "binaryBufferLengths": tuple(b.nbytes for b in bufs),
        }
    )
    compressed = zstandard.ZstdCompressor(level=1).compress(inner)
    parts: list[bytes | memoryview] = [
        len(inner).to_bytes(8, "little"),
        len(compressed).to_bytes(8, "little"),
    ]
    parts.append(compressed)
    infra._append_aligned_buffers(parts, bufs, 16 + len(compressed))
    return b"".join(parts)


@dataclass
class Page:
    """One monitor page's socket and what it has of the shared state."""

    ws: WebSocket
    lock: asyncio.Lock
    """Held for each send: the proxy sends the page's own messages on the same socket."""
    last_id: int = -1
    """It has every broadcast message up to this id (-1: nothing yet)."""
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    sent: int = 0
    """Windows sent to it (the tap's as they came, and catch-ups)."""
    caught_up: int = 0
    """Of those, catch-ups: its first state, or a window after it had fallen behind."""
    failed: bool = False
    """The tap died (a message it could not serialise): the page is closed."""


class Fanout:
    """A robot's monitor pages, fed from one tap of its viser server's broadcast buffer."""

    def __init__(self, server: viser.ViserServer) -> None:
        install()
        self.server = server
        self._ws = server._websock_server
        self.buffer = self._ws._broadcast_buffer
        self._clients: set[int] = set()
        _fanout_clients[id(self.buffer)] = self._clients  # a new server's, never an old one's
        self._ws.on_client_connect(self._mark)
        self._ws.on_client_disconnect(self._unmark)
        self.pages: list[Page] = []
        self.windows = 0
        """Windows the tap serialised (once each, whatever the number of pages)."""
        self._latest: tuple[int, int, bytes] | None = None
        """The tap's last window: (first id, last id, its bytes)."""
        self.catch_ups = 0
        """Catch-up windows made (each shared by the pages that had the same)."""
        self._catch_ups: dict[tuple[int, int], bytes] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._tap: concurrent.futures.Future[None] | None = None
        self._tap_id = 0
        """The tap's cursor id in viser's broadcast buffer: -1, -2, ... (clients count up from 0)."""
        self._page_cursor = -(10**9)
        """The pages' cursor ids there, below the taps'."""
        self._ready = threading.Event()

    def close(self) -> None:
        """The viewer closes: the tap stops and the server's entry goes."""
        self._stop_tap()
        if _fanout_clients.get(id(self.buffer)) is self._clients:
            del _fanout_clients[id(self.buffer)]

    # ------------------------------------------------------------------- viser's side
    async def _mark(self, conn: Any) -> None:
        live = self._ws._live_connections.get(conn.client_id)
        path = getattr(getattr(live, "request", None), "path", "") or ""
        if path.startswith(FANOUT_PATH):
            self._clients.add(conn.client_id)

    async def _unmark(self, conn: Any) -> None:
        self._clients.discard(conn.client_id)

    async def _run_tap(self) -> None:
        """In viser's event loop: each broadcast window serialised once, handed to the pages."""
        tap_id = self._tap_id
        gen = self.buffer.window_generator(tap_id)
        last = -1
        try:
            async for window in gen:
                now = self.buffer.generator_cursors.get(tap_id, last)
                data = encode(window)
                self.windows += 1
                first, last = last + 1, now
                self._ready.set()
                if self._loop is not None:
                    self._loop.call_soon_threadsafe(self._on_window, first, last, data)
        except Exception as exc:  # viser's own producer fails the same way: said, and the pages go
            print(f"pneuma server: monitor fan-out: {exc!r}", flush=True)
            if self._loop is not None:
                self._loop.call_soon_threadsafe(self._tap_failed)
            raise
        finally:
            await gen.aclose()

    def _tap_failed(self) -> None:
        for p in self.pages:
            p.failed = True
            p.wake.set()

    def _start_tap(self) -> None:
        if self._tap is None or self._tap.done():
            self._ready.clear()
            self._latest = None
            loop = self._ws._background_event_loop
            assert loop is not None, "viser's server is not running"
            self._tap_id -= 1
            self._tap = asyncio.run_coroutine_threadsafe(self._run_tap(), loop)

    def _stop_tap(self) -> None:
        if self._tap is not None:
            self._tap.cancel()
            self._tap = None

    # -------------------------------------------------------------------- console's side
    def _on_window(self, first: int, last: int, data: bytes) -> None:
        self._latest = (first, last, data)
        self._catch_ups.clear()
        for p in self.pages:
            p.wake.set()

    def catch_up(self, after_id: int, upto_id: int) -> bytes:
        """One window of the broadcast messages kept with ids in (after_id, upto_id] (viser's buffer
        keeps only the newest per key), with the end-of-replay marker for a page's first state.
        Made once for all the pages that have the same (the console's loop was busy for them all)."""
        made = self._catch_ups.get((after_id, upto_id))
        if made is not None:
            return made
        self.catch_ups += 1
        made = self._catch_ups[(after_id, upto_id)] = self._catch_up(after_id, upto_id)
        return made

    def _catch_up(self, after_id: int, upto_id: int) -> bytes:
        with self.buffer.buffer_lock:
            items = [m for i, m in self.buffer.message_from_id.items() if after_id < i <= upto_id]
        if after_id < 0:
            items.append(vm.ReplayDoneMessage())
        return encode(items)

    async def feed(self, ws: WebSocket, lock: asyncio.Lock) -> None:
        """Send one monitor page the shared state, until cancelled (the page's proxy ends it)."""
        self._loop = asyncio.get_running_loop()
        page = Page(ws, lock)
        self.pages.append(page)
        self._page_cursor -= 1
        cursor = self._page_cursor
        cursors = self.buffer.generator_cursors  # viser's purge floor: what each reader has
        with self.buffer.buffer_lock:  # viser's purge reads them under it, from its own thread
            cursors[cursor] = page.last_id  # a removal is never purged before a page behind has it
        try:
            self._start_tap()
            while not self._ready.is_set():  # the tap's first window: the whole state, for its ids
                if page.failed:
                    raise RuntimeError("the fan-out's tap failed")
                await asyncio.sleep(0.02)
            page.wake.set()
            while True:
                await page.wake.wait()
                page.wake.clear()
                if page.failed:  # the page closes; viser's client reconnects and a new tap serves it
                    raise RuntimeError("the fan-out's tap failed")
                latest = self._latest
                if latest is None:
                    continue
                first, last, raw = latest
                if page.last_id >= 0 and first == page.last_id + 1:
                    data = raw  # it has all before: the window as the tap made it, shared
                elif page.last_id < last:
                    data = self.catch_up(page.last_id, last)
                    page.caught_up += 1
                else:
                    continue
                page.last_id = cursors[cursor] = last
                async with lock, asyncio.timeout(SEND_TIMEOUT_S):
                    await ws.send_bytes(data)
                page.sent += 1
        except (TimeoutError, WebSocketDisconnect, RuntimeError, OSError):
            why = "the scene's fan-out failed" if page.failed else "the page did not take its frames"
            with contextlib.suppress(Exception):
                await ws.close(code=1011, reason=why)
        finally:
            with self.buffer.buffer_lock:
                cursors.pop(cursor, None)
            self.pages.remove(page)
            if not self.pages:
                self._stop_tap()


SHARED_STATE_S = 0.005
"""How old a state the API streams may share: under the robot's publishing period (150 Hz, 6.7 ms)."""


class SharedState:
    """The state text the API streams send (``/api/robots/<id>/stream``), made at most once per
    :data:`SHARED_STATE_S` per robot and shared by all its streams (fifty streams are not fifty views)."""

    def __init__(self, view: Callable[[str], Any]) -> None:
        self._view = view
        self._kept: dict[str, tuple[float, str]] = {}

    def text(self, robot_id: str) -> str:
        now = time.monotonic()
        kept = self._kept.get(robot_id)
        if kept is None or now - kept[0] > SHARED_STATE_S:
            kept = self._kept[robot_id] = (now, self._view(robot_id).to_json())
        return kept[1]
