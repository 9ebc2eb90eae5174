"""One viser server per robot, on loopback, reached only through the console's proxy.

The scene and the plots are shared by every page; the controls are per page and only for operators.
Which page is whose: the proxy opens its upstream WebSocket on a path carrying a one-time nonce
(``/pneuma/<nonce>``) that it registered with :meth:`Viewer.expect`; when viser announces the client,
the viewer reads that path from the client's connection. That one lookup reads a private attribute of
viser (``_websock_server._live_connections``, pinned by the viser version range in pyproject.toml);
a client whose path it cannot read gets the monitor view, never the operator's.
"""

from __future__ import annotations

import secrets
import threading
import time
import urllib.request
from dataclasses import dataclass
from typing import Literal

import viser
from pneuma.server.access.tokens import Identity, Role
from pneuma.server.bridge import RobotLink
from pneuma.server.console import Console
from pneuma.server.endoscope import Endoscope, overview_camera
from pneuma.server.fanout import Fanout
from pneuma.server.panel import OperatorPanel, RefreshLoop, ReplayPanel
from pneuma.server.scene import RobotScene

NotifyColor = Literal["red", "yellow", "orange", "blue", "green", "gray"]
NONCE_TTL_S = 30.0


@dataclass(frozen=True)
class PageIdentity:
    who: Identity
    view: Role
    """The view the page asked for (an operator may open the monitor view)."""


class Viewer:
    def __init__(self, console: Console, link: RobotLink) -> None:
        self.console = console
        self.link = link
        self.server = viser.ViserServer(host="127.0.0.1", port=0, label=f"pneuma {link.id}", verbose=False)
        self.port = self.server.get_port()
        self.server.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        cam = self.server.initial_camera
        cam.position, cam.look_at = overview_camera()  # from the side and above, the arm framed
        self.scene = RobotScene(self.server, link)
        self.fanout = Fanout(self.server)
        self.endoscope = Endoscope(console, link)
        self._expected: dict[str, tuple[float, PageIdentity]] = {}
        self._lock = threading.Lock()
        self.panels: dict[int, OperatorPanel | ReplayPanel] = {}
        self.pages: dict[int, PageIdentity] = {}
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self.refresher = RefreshLoop(lambda: list(self.panels.values()))
        self.scene.start()
        self.refresher.start()
        self.endoscope.start()
        self._html: bytes | None = None

    # ----------------------------------------------------------------------------- identity
    def expect(self, page: PageIdentity) -> str:
        """A nonce for the proxy's upstream path, good for one connection."""
        nonce = secrets.token_urlsafe(16)
        now = time.monotonic()
        with self._lock:
            self._expected = {k: v for k, v in self._expected.items() if now - v[0] < NONCE_TTL_S}
            self._expected[nonce] = (now, page)
        return nonce

    def _identify(self, client: viser.ClientHandle) -> PageIdentity | None:
        ws = getattr(self.server, "_websock_server", None)
        conn = getattr(ws, "_live_connections", {}).get(client.client_id)
        request = getattr(conn, "request", None)
        path = getattr(request, "path", "") or ""
        nonce = path.rsplit("/", 1)[-1] if path.startswith("/pneuma/") else ""
        with self._lock:
            entry = self._expected.pop(nonce, None)
        return None if entry is None else entry[1]

    def _on_connect(self, client: viser.ClientHandle) -> None:
        page = self._identify(client)
        if page is None:
            return  # not through the proxy: the shared scene only
        self.pages[client.client_id] = page
        self.console.leases.page_opened(self.link.id, page.who.name)
        replay = self.link.info is not None and self.link.info.io == "replay"
        if replay and page.who.can_command:
            self.panels[client.client_id] = ReplayPanel(self.link, client)
        elif page.view == Role.OPERATOR and page.who.can_command:
            self.panels[client.client_id] = OperatorPanel(
                self.console, self.link, client, page.who, self.scene.drawn_age
            )
        else:
            client.gui.add_markdown("*Monitor view: watching only.*", order=5)
        panel = self.panels.get(client.client_id)
        operator = panel if isinstance(panel, OperatorPanel) else None
        self.endoscope.page_opened(client, page.who, operator is not None, operator and operator.target)

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        self.endoscope.page_closed(client.client_id)
        panel = self.panels.pop(client.client_id, None)
        if panel is not None:
            panel.close()
        page = self.pages.pop(client.client_id, None)
        if page is not None:
            self.console.leases.page_closed(self.link.id, page.who.name)

    # ---------------------------------------------------------------------------------- page
    def client_html(self) -> bytes:
        """viser's client page, as viser serves it (fetched once from its loopback port)."""
        if self._html is None:
            with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/", timeout=5) as r:
                self._html = r.read()
        return self._html

    def notify_all(self, title: str, body: str, color: NotifyColor = "yellow") -> None:
        for client in self.server.get_clients().values():
            client.add_notification(title=title, body=body, color=color, auto_close_seconds=6.0)

    def close(self) -> None:
        self.scene.stop()
        self.fanout.close()
        self.refresher.stop()
        self.endoscope.stop()
        self.server.stop()
