"""Faults across a real network (issue 14, item 3): Linux network namespaces joined by veth links, real
``pneuma`` processes run with ``ip netns exec``, every link mutual TLS through ``pneuma router`` with
its access control.

The router, the console (``pneuma server``) and the commanding script run in this process's own
namespace (the control room); robot ``arm1`` runs in namespace ``r1`` and joins the router through a
fault-injecting TCP proxy (:class:`FaultProxy`: a delay, periodic stalls; this kernel has no
``netem``), ``arm2`` in ``r2`` directly, the recorder in ``mon``. Measured and printed: how long the
console takes to show a cut robot offline and online again, and how long everything takes to come
back after the router is restarted.

Needs root and ``ip netns``: skipped with the reason where they cannot be created."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from _pneuma_proc import PNEUMA, Proc

"""Generous: a robot process starts in 2-5 s, in 15-40 s on a loaded shared host."""
TAG = f"pf{os.getpid() % 100000}"
"""Prefix of every namespace and veth made here (unique per run, at most 15 characters a name)."""
NETS = {"r1": 1, "r2": 2, "mon": 3, "far": 4}
"""Namespace -> its /24: 10.231.N.1 is this namespace's end of the veth, 10.231.N.2 the other's."""
OFFLINE_WITHIN_S = 1.0
BACK_WITHIN_S = 5.0
POLL_S = 0.02
HOST_EVENTS = ("loop_behind", "loop_recovered")
"""Events a loaded host gives any robot at any time, not the network's doing."""


def _sh(*argv: str) -> None:
    out = subprocess.run(list(argv), capture_output=True, text=True, timeout=20)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: {out.stderr.strip()}")


def _host(name: str) -> str:
    return f"10.231.{NETS[name]}.1"


def _dev(name: str) -> str:
    return f"{TAG}{name}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


# ------------------------------------------------------------------------------- the proxy
class FaultProxy:
    """A TCP proxy on ``listen`` to ``upstream``: in each direction every chunk is passed on
    ``delay_s`` after it arrived, and nothing is passed during a stall (``stall_s`` at the start of
    every ``stall_every_s``); with neither, a plain pipe. :meth:`reset` closes every connection
    through it (both sides see their link drop). Runs its own asyncio loop in a thread."""

    def __init__(self, listen: tuple[str, int], upstream: tuple[str, int]) -> None:
        self.listen, self.upstream = listen, upstream
        self.delay_s = 0.0
        self.stall_s = 0.0
        self.stall_every_s = 1.0
        self._t0 = time.monotonic()
        self._writers: set[asyncio.StreamWriter] = set()
        self._refuse_until = 0.0
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        assert self._ready.wait(10), "the fault proxy did not start"

    def degrade(self, delay_s: float, stall_s: float, stall_every_s: float = 1.0) -> None:
        self._t0 = time.monotonic()
        self.delay_s, self.stall_s, self.stall_every_s = delay_s, stall_s, stall_every_s

    def clean(self) -> None:
        self.delay_s = self.stall_s = 0.0

    def reset(self, refuse_s: float = 0.3) -> int:
        """Abort every live connection through the proxy, at once, and refuse new ones for
        ``refuse_s`` (a reconnect within one publishing period would lose nothing to report); how
        many there were."""
        self._refuse_until = time.monotonic() + refuse_s

        async def close_all() -> int:
            live = [w for w in self._writers if not w.is_closing()]
            for w in live:
                w.transport.abort()
            self._writers -= set(live)
            return len(live) // 2  # each connection is a pair of streams

        return asyncio.run_coroutine_threadsafe(close_all(), self._loop).result(timeout=5)

    def live(self) -> int:
        """How many connections run through the proxy now."""

        async def count() -> int:
            return sum(1 for w in self._writers if not w.is_closing()) // 2

        return asyncio.run_coroutine_threadsafe(count(), self._loop).result(timeout=5)

    def _stalled(self) -> bool:
        return self.stall_s > 0 and (time.monotonic() - self._t0) % self.stall_every_s < self.stall_s

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)

        async def start() -> None:
            self._server = await asyncio.start_server(self._accept, *self.listen)
            self._ready.set()

        self._loop.run_until_complete(start())
        self._loop.run_forever()

    async def _accept(self, down_r: asyncio.StreamReader, down_w: asyncio.StreamWriter) -> None:
        if time.monotonic() < self._refuse_until:
            down_w.transport.abort()
            return
        try:
            up_r, up_w = await asyncio.open_connection(*self.upstream)
        except OSError:
            down_w.close()
            return
        self._writers |= {down_w, up_w}
        await asyncio.gather(self._pipe(down_r, up_w), self._pipe(up_r, down_w), return_exceptions=True)

    async def _pipe(self, src: asyncio.StreamReader, dst: asyncio.StreamWriter) -> None:
        chunks: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

        async def send() -> None:
            while True:
                arrived, data = await chunks.get()
                if not data:
                    break
                while (left := arrived + self.delay_s - time.monotonic()) > 0 or self._stalled():
                    await asyncio.sleep(max(left, 0.005))
                dst.write(data)
                await dst.drain()

        sender = asyncio.ensure_future(send())
        try:
            while data := await src.read(65536):
                await chunks.put((time.monotonic(), data))
        finally:
            await chunks.put((0.0, b""))
            with contextlib.suppress(Exception):
                await sender
            dst.close()

    def close(self) -> None:
        self._loop.call_soon_threadsafe(self._server.close)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5)


# ---------------------------------------------------------------------------- processes
def in_ns(ns: str | None) -> list[str]:
    """The prefix that runs a process in this module's namespace ``ns`` (none: the test's own)."""
    return ["ip", "netns", "exec", f"{TAG}{ns}"] if ns else []


def _netns_reason() -> str | None:
    """Why namespaces cannot be made here, or None."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return "needs root (ip netns, veth links, tc)"
    if shutil.which("ip") is None or shutil.which("tc") is None:
        return "needs the ip and tc commands (iproute2)"
    probe = f"{TAG}probe"
    try:
        _sh("ip", "netns", "add", probe)
        _sh("ip", "link", "add", f"{probe}a", "type", "veth", "peer", "name", "eth0", "netns", probe)
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:
        return f"cannot create a network namespace with a veth link: {exc}"
    finally:
        subprocess.run(["ip", "link", "del", f"{probe}a"], capture_output=True)
        subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _make_nets() -> None:
    for name, n in NETS.items():
        ns, dev = f"{TAG}{name}", _dev(name)
        _sh("ip", "netns", "add", ns)
        _sh("ip", "link", "add", dev, "type", "veth", "peer", "name", "eth0", "netns", ns)
        _sh("ip", "addr", "add", f"10.231.{n}.1/24", "dev", dev)
        _sh("ip", "link", "set", dev, "up")
        _sh("ip", "-n", ns, "addr", "add", f"10.231.{n}.2/24", "dev", "eth0")
        _sh("ip", "-n", ns, "link", "set", "eth0", "up")
        _sh("ip", "-n", ns, "link", "set", "lo", "up")


def _drop_nets() -> None:
    for name in NETS:
        subprocess.run(["ip", "link", "del", _dev(name)], capture_output=True)
        subprocess.run(["ip", "netns", "del", f"{TAG}{name}"], capture_output=True)


@dataclass
class Site:
    certs: Path
    env: dict[str, str]
    port: int
    proxy: FaultProxy
    procs: dict[str, Proc] = field(default_factory=dict)
    console: object = None
    figures: dict[str, float] = field(default_factory=dict)

    def router_argv(self) -> list[str]:
        listen = [f"tcp/{h}:{self.port}" for h in ("127.0.0.1", _host("r2"), _host("mon"), _host("far"))]
        argv = ["router", *[a for e in listen for a in ("--listen", e)], "--certs", str(self.certs)]
        return [*argv, "--downsample-on", _dev("far")]  # the slow link to the remote site

    def start_router(self) -> None:
        self.procs["router"] = Proc(self.router_argv(), self.env)
        self.procs["router"].wait_for(": ready")

    @property
    def local(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def robots(self) -> dict[str, dict]:
        """The console's ``GET /api/robots``, by id."""
        stack = self.console
        req = urllib.request.Request(
            f"{stack.base}/api/robots",  # type: ignore[attr-defined]
            headers={"Authorization": f"Bearer {stack.operator_token}"},  # type: ignore[attr-defined]
        )
        with urllib.request.urlopen(req, timeout=2) as r:
            return {x["id"]: x for x in json.loads(r.read())}

    def lease(self, robot_id: str, method: str) -> dict:
        """The console's operator takes (POST) or releases (DELETE) the robot's lease: its answer."""
        stack = self.console
        req = urllib.request.Request(
            f"{stack.base}/api/robots/{robot_id}/lease",  # type: ignore[attr-defined]
            headers={"Authorization": f"Bearer {stack.operator_token}"},  # type: ignore[attr-defined]
            method=method,
        )
        with urllib.request.urlopen(req, timeout=5) as r:
            return dict(json.loads(r.read()))

    def online(self, robot_id: str) -> bool:
        seen = self.robots().get(robot_id)
        return seen is not None and bool(seen["online"])

    def recorder(
        self, seconds: float, ns: str = "mon", router: str | None = None, robot: str = "arm1"
    ) -> Proc:
        """``pneuma record`` of ``robot`` for ``seconds`` from namespace ``ns`` (through ``router``,
        default the site's router)."""
        out = Path(self.env["PNEUMA_HOME"]) / f"rec-{time.monotonic_ns()}.mcap"
        argv = ["record", "--id", robot, "--out", str(out), "--duration", str(seconds)]
        argv += ["--router", router or f"tcp/{_host(ns)}:{self.port}", "--certs", str(self.certs)]
        return Proc(argv, self.env, in_ns(ns))

    def record(self, seconds: float) -> str:
        """``pneuma record`` of arm1 for ``seconds`` from namespace ``mon``; its output."""
        rec = self.recorder(seconds)
        text = rec.output()
        assert rec.proc.returncode == 0, text
        return text


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Site]:
    """The namespaces, certificates, router, proxy, both robots and the console, once for the
    module; everything is stopped and every namespace and veth removed, also on failure."""
    reason = _netns_reason()
    if reason is not None:
        pytest.skip(reason)
    tmp = tmp_path_factory.mktemp("netns")
    env = dict(os.environ, PNEUMA_HOME=str(tmp / "home"), PYTHONUNBUFFERED="1")
    old_home = os.environ.get("PNEUMA_HOME")
    os.environ["PNEUMA_HOME"] = env["PNEUMA_HOME"]  # the robots' commander credentials, for the script
    certs = tmp / "certs"
    hosts = [a for n in NETS for a in ("--host", _host(n))]
    made = subprocess.run(
        [
            *PNEUMA,
            "certs",
            "--out",
            str(certs),
            "--robot",
            "arm1",
            "--robot",
            "arm2",
            "--script",
            "lab",
            *hosts,
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert made.returncode == 0, made.stderr
    port = _free_port()
    proxy: FaultProxy | None = None
    s: Site | None = None
    try:
        _make_nets()
        proxy = FaultProxy((_host("r1"), _free_port()), ("127.0.0.1", port))
        s = Site(certs, env, port, proxy)
        s.start_router()
        via_proxy = f"tcp/{proxy.listen[0]}:{proxy.listen[1]}"
        for rid, ns, ep in (("arm1", "r1", via_proxy), ("arm2", "r2", f"tcp/{_host('r2')}:{port}")):
            argv = ["robot", "--id", rid, "--router", ep, "--certs", str(certs), "--servo-timeout-ms", "100"]
            s.procs[rid] = Proc(argv, env, in_ns(ns))
        for rid in ("arm1", "arm2"):
            s.procs[rid].wait_for(": ready")
        from pneuma.robot.cli.stack import start_console

        s.console = start_console(
            s.local, _free_port(), "arm1", network=["--router", s.local, "--certs", str(certs)]
        )
        yield s
    finally:
        if s is not None:
            if s.console is not None:
                s.console.stop()  # type: ignore[attr-defined]
            for p in reversed(list(s.procs.values())):
                p.stop()
            print(f"\nnetns fault figures: {json.dumps(s.figures)}", file=sys.stderr)
        if proxy is not None:
            proxy.close()
        _drop_nets()
        if old_home is None:
            os.environ.pop("PNEUMA_HOME", None)
        else:
            os.environ["PNEUMA_HOME"] = old_home


# ------------------------------------------------------------------------------- helpers
@pytest.fixture(scope="module")
def arm1(site: Site) -> Iterator:
    """The script ``lab`` commanding arm1 through the router, from the control room."""
    from pneuma.robot.client import connect

    with connect(router=site.local, certs=site.certs, name="lab", robot_id="arm1") as arm:
        arm.take_control()
        arm.enable()
        arm.home(timeout_s=30)
        arm.register_rcm(wait_still_s=30)
        yield arm


def _pivoting(arm: object) -> list[float]:
    """arm1 in pivot mode, streamed where it is, its setpoint settled there; that setpoint. Again
    if the robot's 100 ms servo watchdog fired meanwhile (the loaded host can stall the stream)."""
    for _ in range(3):
        arm.set_mode("pivot")  # type: ignore[attr-defined]
        arm.servo_pivot(*arm.pivot_now())  # type: ignore[attr-defined]
        settled = None
        for _ in range(20):
            time.sleep(0.25)
            v = arm.view()  # type: ignore[attr-defined]
            if v.operating_state.mode.value != "pivot" or v.pivot_setpoint is None:
                break
            sp = list(v.pivot_setpoint)
            if settled is not None and max(abs(a - b) for a, b in zip(sp, settled, strict=True)) < 1e-5:
                return sp
            settled = sp
    raise AssertionError(f"arm1 did not settle in pivot mode: {arm.view().operating_state}")  # type: ignore[attr-defined]


def _holds(arm: object, setpoint: list[float]) -> None:
    """Heard afresh, ENABLED in hold, the pivot setpoint where it was (it has not moved by itself)."""
    v = arm.wait_for(  # type: ignore[attr-defined]
        lambda v: v.age_s < 0.5 and v.operating_state.mode.value == "hold", 5, "arm1 holding"
    )
    st = v.operating_state
    assert st.state.value == "ENABLED", st
    assert (
        v.pivot_setpoint is None
        or max(abs(a - b) for a, b in zip(v.pivot_setpoint, setpoint, strict=True)) < 1e-3
    ), f"the pivot setpoint moved from {setpoint} to {v.pivot_setpoint}"


def _until(cond: object, timeout_s: float) -> float:
    """Seconds until ``cond()`` holds, polled every POLL_S; an AssertionError past ``timeout_s``."""
    t0 = time.monotonic()
    while not cond():  # type: ignore[operator]
        assert time.monotonic() - t0 < timeout_s, f"not within {timeout_s} s"
        time.sleep(POLL_S)
    return time.monotonic() - t0


def _events_of(site: Site, robot_id: str) -> tuple[object, list[str]]:
    """A monitor's subscription to the robot's events and the keys' payloads it receives."""
    import zenoh
    from pneuma.robot.node.certs import role_files
    from pneuma.robot.node.config import client_config

    session = zenoh.open(client_config(router=site.local, tls=role_files(site.certs, "monitor")))
    got: list[str] = []
    session.declare_subscriber(f"pneuma/{robot_id}/events", lambda s: got.append(s.payload.to_string()))
    return session, got


# --------------------------------------------------------------------------------- tests
def test_a_cut_link_holds_the_robot_the_console_shows_it_offline_and_back_the_other_unaffected(
    site: Site, arm1: object
) -> None:
    setpoint = _pivoting(arm1)
    holder = site.lease("arm1", "POST")["holder"]  # the console's operator holds it too
    session, arm2_events = _events_of(site, "arm2")
    arm2_offline: list[float] = []
    try:
        assert site.online("arm1") and site.online("arm2")
        t_cut = time.monotonic()
        _sh("ip", "link", "set", _dev("r1"), "down")

        def arm1_gone() -> bool:
            if not site.online("arm2"):
                arm2_offline.append(time.monotonic() - t_cut)
            return not site.online("arm1")

        offline_s = _until(arm1_gone, 3.0)
        site.figures["cut_offline_detection_s"] = round(offline_s, 3)
        time.sleep(1.5)  # cut for a while: the robot's watchdog and commander loss have fired
        _sh("ip", "link", "set", _dev("r1"), "up")
        back_s = _until(lambda: site.online("arm1"), 10.0)
        site.figures["cut_back_online_s"] = round(back_s, 3)
        print(f"cut: offline after {offline_s:.3f} s, back {back_s:.3f} s after the link's return")
        assert offline_s < OFFLINE_WITHIN_S, f"shown offline after {offline_s:.2f} s"
        assert back_s < BACK_WITHIN_S, f"back after {back_s:.2f} s"
        assert not arm2_offline, f"arm2 was shown offline at {arm2_offline} s"
        # the shared host's own timing events (loop_behind, loop_recovered) are not the network's
        link_events = [e for e in arm2_events if json.loads(e)["kind"] not in HOST_EVENTS]
        assert link_events == [], f"arm2 had events: {link_events}"
    finally:
        _sh("ip", "link", "set", _dev("r1"), "up")
        session.close()  # type: ignore[attr-defined]
    # the script's stream never stopped, yet the robot stays in hold: only a new mode command resumes it
    time.sleep(1.0)
    _holds(arm1, setpoint)
    st = arm1.view().operating_state  # type: ignore[attr-defined]
    assert st.last_event in ("servo_timeout", "commanders_lost"), st.last_event
    # the console's lease ended with the robot's token: an operator must take it anew
    after = site.robots()["arm1"]["lease"]["holder"]
    site.figures["cut_console_lease"] = f"{holder} before, {after} after"  # type: ignore[assignment]
    assert holder == "up-operator" and after is None, (holder, after)
    assert st.commanders == ["lab"], f"commanders after the return: {st.commanders}"
    assert _pivoting(arm1) is not None  # the operator's explicit action resumes the stream
    arm1.set_mode("hold")  # type: ignore[attr-defined]


def test_a_delayed_stalling_link_holds_the_robot_within_its_watchdog(site: Site, arm1: object) -> None:
    setpoint = _pivoting(arm1)
    site.proxy.degrade(delay_s=0.05, stall_s=0.2, stall_every_s=1.0)
    try:
        text = site.record(2.5)
        listed = [site.online("arm1") for _ in range(5)]
    finally:
        site.proxy.clean()
    _holds(arm1, setpoint)
    last = arm1.view().operating_state.last_event  # type: ignore[attr-defined]
    gaps = next((x for x in text.splitlines() if x.startswith(("GAPS", "no gaps"))), "")
    site.figures["stalling_link_recorder"] = gaps  # type: ignore[assignment]
    site.figures["stalling_link_hold_reason"] = last  # type: ignore[assignment]
    site.figures["stalling_link_listed"] = all(listed)  # type: ignore[assignment]
    print(f"50 ms delay, 200 ms stalls each second: held by {last}, the recorder says {gaps!r}")
    assert last in ("servo_timeout", "commanders_lost"), last
    assert all(listed), "a 200 ms stall is under the 500 ms lease: the robot stays listed"


def test_a_recorder_reports_the_gaps_of_a_link_reset_and_the_robot_holds_and_comes_back(
    site: Site, arm1: object
) -> None:
    setpoint = _pivoting(arm1)
    rec = site.recorder(3.0)
    rec.wait_for("recording to")
    time.sleep(1.0)
    _until(lambda: site.proxy.live() > 0, 2.0)  # arm1's link runs through the proxy
    cut = site.proxy.reset()  # arm1's link to the router drops; the robot reconnects by itself
    text = rec.output()
    assert cut > 0, f"no connection through the proxy to reset: {text}"
    assert rec.proc.returncode == 0, text
    gaps = next((x for x in text.splitlines() if x.startswith("GAPS")), None)
    site.figures["reset_link_recorder"] = gaps  # type: ignore[assignment]
    print(f"a reset link: the recorder says {gaps!r}")
    assert gaps is not None, text
    _until(lambda: site.online("arm1"), BACK_WITHIN_S)
    _holds(arm1, setpoint)


def test_a_restarted_router_brings_everything_back_without_restarting_anything_else(
    site: Site, arm1: object
) -> None:
    setpoint = _pivoting(arm1)
    site.procs["router"].stop()
    time.sleep(1.0)
    t_start = time.monotonic()
    site.start_router()
    ready_s = time.monotonic() - t_start
    back_s = _until(lambda: site.online("arm1") and site.online("arm2"), 15.0)
    site.figures["router_restart_ready_s"] = round(ready_s, 3)
    site.figures["router_restart_both_online_s"] = round(back_s, 3)
    print(f"router restart: ready in {ready_s:.2f} s, both robots on the console {back_s:.2f} s later")
    assert back_s < BACK_WITHIN_S, f"back after {back_s:.2f} s"
    _holds(arm1, setpoint)
    for rid in ("arm1", "arm2"):
        assert site.procs[rid].proc.poll() is None, f"{rid} exited"


# -------------------------------------------------------------------- item 4: a remote site
def _rates_hz(text: str) -> dict[str, float]:
    """A recorder's summary table: topic -> rate (Hz)."""
    rows = [x.split() for x in text.splitlines() if x.startswith("pneuma/")]
    return {r[0]: float(r[2]) for r in rows}


def _tx_bytes(dev: str) -> int:
    return int(Path(f"/sys/class/net/{dev}/statistics/tx_bytes").read_text())


def test_a_remote_site_monitors_within_1_mbit_and_a_lan_recorder_records_150_hz_gap_free(site: Site) -> None:
    """The site's router downsamples what leaves by the slow link (``--downsample-on``), limited to
    1 Mbit/s by ``tc tbf``; the remote site's router joins it (``--connect``) and its recorder
    records at the remote rates while a recorder on the LAN (another namespace, a clean link)
    records the full 150 Hz without a gap."""
    from pneuma.robot.node.config import REMOTE_RATES_HZ

    dev = _dev("far")
    _sh("tc", "qdisc", "add", "dev", dev, "root", "tbf", "rate", "1mbit", "burst", "16kb", "latency", "100ms")
    far_port, upstream = _free_port(), f"tcp/{_host('far')}:{site.port}"
    argv = ["router", "--listen", f"tcp/127.0.0.1:{far_port}", "--connect", upstream]
    remote = Proc([*argv, "--certs", str(site.certs)], site.env, in_ns("far"))
    try:
        banner = remote.wait_for(": ready")
        assert "a remote site's router" in banner and "as monitor" in banner, banner
        window_s = 3.0
        far = site.recorder(window_s + 1.0, "far", f"tcp/127.0.0.1:{far_port}")
        far2 = site.recorder(window_s + 1.0, "far", f"tcp/127.0.0.1:{far_port}", robot="arm2")
        lan = site.recorder(window_s + 1.0)
        far.wait_for("recording to")
        far2.wait_for("recording to")
        tx0, t0 = _tx_bytes(dev), time.monotonic()
        time.sleep(window_s)
        link_mbit_s = (_tx_bytes(dev) - tx0) * 8 / (time.monotonic() - t0) / 1e6
        far_text, far2_text, lan_text = far.output(), far2.output(), lan.output()
    finally:
        remote.stop()
        subprocess.run(["tc", "qdisc", "del", "dev", dev, "root"], capture_output=True)
    far_hz, lan_hz = _rates_hz(far_text), _rates_hz(lan_text)
    js = "pneuma/arm1/arm/measured_js"
    site.figures["remote_link_mbit_s"] = round(link_mbit_s, 3)
    site.figures["remote_measured_js_hz"] = far_hz.get(js, 0.0)
    site.figures["remote_operating_state_hz"] = far_hz.get("pneuma/arm1/operating_state", 0.0)
    site.figures["lan_measured_js_hz"] = lan_hz.get(js, 0.0)
    print(
        f"remote site: {link_mbit_s:.3f} Mbit/s on the slow link; rates there {far_hz}; on the LAN {lan_hz}"
    )
    assert link_mbit_s < 1.0, f"{link_mbit_s:.2f} Mbit/s on a 1 Mbit/s link"
    assert 0 < far_hz[js] <= REMOTE_RATES_HZ["arm/measured_js"] * 1.5, far_text
    assert far_hz["pneuma/arm1/operating_state"] > 10, "operating_state is not downsampled (20 Hz)"
    js2 = "pneuma/arm2/arm/measured_js"  # each robot at its own rate: one window for both starved one
    far2_hz = _rates_hz(far2_text)
    site.figures["remote_arm2_measured_js_hz"] = far2_hz.get(js2, 0.0)
    assert (
        REMOTE_RATES_HZ["arm/measured_js"] * 0.5
        <= far2_hz.get(js2, 0.0)
        <= REMOTE_RATES_HZ["arm/measured_js"] * 1.5
    ), far2_text
    assert lan_hz[js] > 100, f"the LAN's own stream was cut: {lan_text}"
    assert "no gaps: every topic's seq is contiguous" in lan_text, lan_text
