"""The monitor fan-out (server/fanout.py) on a real viser server, in-process: each shared window is
serialised once whatever the number of pages, an up-to-date page gets every window as the tap made
it, a stalled page holds one send and then gets one window with only the latest state (nothing
queued for it) while the others go on, and a joining page gets the whole state then viser's
end-of-replay marker. The pages are fakes of the console's WebSocket (``send_bytes``)."""

from __future__ import annotations

import asyncio
import time
from typing import Any

import pytest
import viser
from pneuma.server import fanout
from pneuma.server.fanout import Fanout
from pneuma.server.page_load import decode_window


class FakePage:
    """A page's socket: records what it is sent; ``stall`` holds every send until released."""

    def __init__(self, stall: bool = False) -> None:
        self.windows: list[bytes] = []
        self.started = 0
        self._go = asyncio.Event()
        if not stall:
            self._go.set()

    async def send_bytes(self, data: bytes) -> None:
        self.started += 1
        await self._go.wait()
        self.windows.append(data)

    async def close(self, code: int = 1000, reason: str = "") -> None:
        pass

    def release(self) -> None:
        self._go.set()

    def positions(self, name: str) -> list[tuple[float, ...]]:
        """Every position of scene node ``name`` it was sent, in order."""
        out = []
        for w in self.windows:
            for m in decode_window(w):
                if m["type"] == "SetPositionMessage" and m["name"] == name:
                    out.append(tuple(m["position"]))
        return out

    def types(self, i: int) -> list[str]:
        return [m["type"] for m in decode_window(self.windows[i])]


async def until(cond: Any, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.01)


def test_one_serialisation_per_window_and_a_stalled_page_skipped_to_the_latest(
    server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    frame = server.scene.add_frame("/moving", position=(0.0, 0.0, 0.0))
    server.scene.add_icosphere("/still", radius=0.01)
    encoded = [0]
    real_encode = fanout.encode

    def counting(messages: Any) -> bytes:
        encoded[0] += 1
        return real_encode(messages)

    monkeypatch.setattr(fanout, "encode", counting)
    fan = Fanout(server)
    moves = 20

    async def main() -> tuple[list[FakePage], FakePage]:
        fast = [FakePage() for _ in range(5)]
        slow = FakePage(stall=True)
        tasks = [asyncio.create_task(fan.feed(p, asyncio.Lock())) for p in [*fast, slow]]  # type: ignore[arg-type]
        await until(lambda: all(p.windows for p in fast) and slow.started == 1)
        joined_encodes = encoded[0]
        for i in range(1, moves + 1):
            frame.position = (0.001 * i, 0.0, 0.0)
            await asyncio.sleep(0.04)  # one window each (viser windows at 60 Hz)
        last = (0.001 * moves, 0.0, 0.0)
        await until(lambda: all(p.positions("/moving")[-1:] == [last] for p in fast))
        # each move was serialised once for all six pages (the tap), none per page
        assert encoded[0] - joined_encodes <= moves + 2, (encoded[0], joined_encodes)
        assert slow.started == 1 and slow.windows == []  # one send in flight, nothing queued behind it
        slow.release()
        await until(lambda: len(slow.windows) == 2)
        await asyncio.sleep(0.2)
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        return fast, slow

    fast, slow = asyncio.run(main())
    for p in fast:
        # an up-to-date page got every move, in order, after its first state
        got = p.positions("/moving")
        assert got[-moves:] == [(0.001 * i, 0.0, 0.0) for i in range(1, moves + 1)]
        assert "ReplayDoneMessage" in p.types(0) and "IcosphereMessage" in p.types(0)
    # the stalled page: its first state, then one window with only the newest position
    assert "ReplayDoneMessage" in slow.types(0)
    assert slow.positions("/moving")[-1] == (0.001 * moves, 0.0, 0.0)
    second = decode_window(slow.windows[1])
    assert [m["position"] for m in second if m["type"] == "SetPositionMessage"] == [[0.001 * moves, 0.0, 0.0]]
    assert "IcosphereMessage" not in [m["type"] for m in second]  # what it had is not sent again
    assert fan.pages == []  # the pages gone, the tap stops


def test_viser_runs_no_broadcast_for_a_fanout_connection(server: viser.ViserServer) -> None:
    """The fan-out connection of a page gets its own messages only: the shared state is the tap's."""
    import msgspec.msgpack
    import websockets
    from pneuma.server.page_load import CAMERA

    server.scene.add_icosphere("/shared", radius=0.01)
    Fanout(server)

    async def first_windows(path: str) -> list[str]:
        url = f"ws://127.0.0.1:{server.get_port()}{path}"
        proto = [websockets.Subprotocol(f"viser-v{viser.__version__}")]
        async with websockets.connect(url, subprotocols=proto, max_size=None) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            types: list[str] = []
            deadline = time.monotonic() + 1.5
            while time.monotonic() < deadline:
                try:
                    msg = await asyncio.wait_for(ws.recv(), 0.3)
                except TimeoutError:
                    continue
                if isinstance(msg, bytes):
                    types += [m["type"] for m in decode_window(msg)]
            return types

    plain = asyncio.run(first_windows("/pneuma/x"))
    fanned = asyncio.run(first_windows(f"{fanout.FANOUT_PATH}y"))
    assert "IcosphereMessage" in plain and "ReplayDoneMessage" in plain
    assert "IcosphereMessage" not in fanned and "ReplayDoneMessage" not in fanned


def test_a_tap_that_fails_closes_its_pages_and_the_next_page_gets_a_new_one(
    server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A window the tap cannot serialise ends that tap (viser's own producer fails the same way):
    its pages are closed (viser's client reconnects), and a page that comes next is served."""
    frame = server.scene.add_frame("/moving")
    fan = Fanout(server)
    real_encode = fanout.encode
    broken = [False]

    def encode(messages: Any) -> bytes:
        if broken[0] and any(getattr(m, "name", "") == "/moving" for m in messages):
            raise ValueError("a message that cannot be serialised")
        return real_encode(messages)

    monkeypatch.setattr(fanout, "encode", encode)

    async def main() -> tuple[FakePage, FakePage, int]:
        first = FakePage()
        task = asyncio.create_task(fan.feed(first, asyncio.Lock()))  # type: ignore[arg-type]
        await until(lambda: bool(first.windows))
        broken[0] = True
        frame.position = (0.01, 0.0, 0.0)
        await asyncio.wait_for(task, 10)  # the page's feed ends: its socket is closed
        broken[0] = False
        second = FakePage()
        task = asyncio.create_task(fan.feed(second, asyncio.Lock()))  # type: ignore[arg-type]
        await until(lambda: bool(second.windows))
        frame.position = (0.02, 0.0, 0.0)
        await until(lambda: (0.02, 0.0, 0.0) in second.positions("/moving"))
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        return first, second, len(fan.pages)

    first, second, left = asyncio.run(main())
    assert (0.01, 0.0, 0.0) not in first.positions("/moving")
    assert second.positions("/moving")[0] == (0.01, 0.0, 0.0)  # its first state has the newest pose
    assert left == 0


def test_a_new_viewers_connections_never_inherit_an_old_servers_marks(server: viser.ViserServer) -> None:
    """The fan-out marks are per viser server: one made anew starts with none (even where an old
    server's buffer had the same id), and closing it drops them."""
    buffer = server._websock_server._broadcast_buffer
    fanout._fanout_clients[id(buffer)] = {0, 1}  # as a closed server's at the same address would be
    fan = Fanout(server)
    assert fanout._fanout_clients[id(buffer)] == set()
    fan.close()
    assert id(buffer) not in fanout._fanout_clients


def test_a_removal_reaches_a_page_that_was_behind_when_viser_purged(server: viser.ViserServer) -> None:
    """viser purges a removed node's messages once every reader has them (on each connect); a page
    behind the tap is a reader too, so its catch-up (two windows behind: from viser's buffer, not the
    tap's bytes) still carries the removal."""
    doomed = server.scene.add_icosphere("/doomed", radius=0.01)
    fan = Fanout(server)

    async def main() -> FakePage:
        slow = FakePage(stall=True)
        task = asyncio.create_task(fan.feed(slow, asyncio.Lock()))  # type: ignore[arg-type]
        await until(lambda: slow.started == 1)
        doomed.remove()
        await until(lambda: fan.windows >= 2)  # the tap has the removal ...
        await asyncio.sleep(0.05)
        server.scene.add_frame("/later")
        await until(lambda: fan.windows >= 3)  # ... and a window after it: the page is two behind
        server._run_garbage_collector()  # as when a page connects
        slow.release()
        await until(lambda: len(slow.windows) == 2)
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        return slow

    slow = asyncio.run(main())
    assert "IcosphereMessage" in slow.types(0)
    removed = [m for m in decode_window(slow.windows[1]) if m["type"] == "RemoveSceneNodeMessage"]
    assert [m["name"] for m in removed] == ["/doomed"]
