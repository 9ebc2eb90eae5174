"""``pneuma router --downsample-on IFACE`` in process, no root needed: a router-mode session with the
remote-site downsampling on the loopback interface, a publisher and a subscriber as its clients. What
leaves the router by that interface comes at the remote rates (``REMOTE_RATES_HZ``), each robot's on
its own, the operating state untouched; the netns test (``test_netns_faults.py``) shows the same on
a slow veth with the LAN's own interface untouched."""

from __future__ import annotations

import socket
import threading
import time
from collections import Counter

import pytest
import zenoh
from pneuma.robot import protocol as P  # noqa: N812
from pneuma.robot.node.config import REMOTE_RATES_HZ, client_config, downsampling, router_config

PUBLISH_HZ = 150.0
WINDOW_S = 2.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_the_remote_rates_cut_the_150_hz_streams_and_leave_the_operating_state() -> None:
    rules = {r["key_expr"]: r["freq"] for r in downsampling(["eth1"], ["arm1", "arm2"])[0]["rules"]}
    for rid in ("arm1", "arm2"):
        assert rules[f"pneuma/{rid}/{P.ARM_MEASURED_JS}"] == 10.0
        assert rules[f"pneuma/{rid}/{P.SIM_TRUTH}"] == rules[f"pneuma/{rid}/{P.PRESSURES}"] == 2.0
        for untouched in (P.OPERATING_STATE, P.EVENTS, P.COMMAND_LOG, P.INFO):
            assert f"pneuma/{rid}/{untouched}" not in rules
    assert not any("*" in k for k in rules), "a wildcard rule shares one rate window among robots"


@pytest.mark.parametrize("bad", [[], [""], ["tcp/127.0.0.1:7447"]])
def test_downsampling_refuses_what_is_not_an_interface_name(bad: list[str]) -> None:
    with pytest.raises(ValueError, match="give network interface names"):
        downsampling(bad, ["arm1"])


def test_downsampling_needs_the_robot_ids() -> None:
    with pytest.raises(ValueError, match="needs the robot ids"):
        downsampling(["eth1"], [])
    with pytest.raises(ValueError, match="robot id 'arm 1'"):
        downsampling(["eth1"], ["arm 1"])


def test_a_router_downsampling_on_an_interface_sends_the_remote_rates_out_of_it() -> None:
    """Two robots publishing in step through one router: each robot's stream at its remote rate
    (one window for both would pass only the robot that publishes first)."""
    robots = ("arm1", "arm2")
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = zenoh.open(router_config([endpoint], downsample_on=["lo"], robot_ids=list(robots)))
    pub = zenoh.open(client_config(router=endpoint))
    sub = zenoh.open(client_config(router=endpoint))
    got: Counter[tuple[str, str]] = Counter()
    lock = threading.Lock()

    def count(sample: zenoh.Sample) -> None:
        _, rid, suffix = str(sample.key_expr).split("/", 2)
        with lock:
            got[rid, suffix] += 1

    keys = (P.ARM_MEASURED_JS, P.SIM_TRUTH, P.OPERATING_STATE)
    try:
        sub.declare_subscriber("pneuma/*/**", count)
        publishers = [pub.declare_publisher(f"pneuma/{rid}/{k}") for rid in robots for k in keys]
        time.sleep(0.5)  # the subscription reaches the publisher's side
        t0 = time.monotonic()
        n = 0
        while (t := time.monotonic() - t0) < WINDOW_S:
            for p in publishers:
                p.put(b"{}")
            n += 1
            time.sleep(max(0.0, n / PUBLISH_HZ - (time.monotonic() - t0)))
        time.sleep(0.3)
    finally:
        for s in (sub, pub, router):
            s.close()
    sent_hz = n / t
    assert sent_hz > 100, f"published at {sent_hz:.0f} Hz only (a loaded host)"
    for rid in robots:
        rate = {k: got[rid, k] / t for k in keys}
        assert rate[P.ARM_MEASURED_JS] <= REMOTE_RATES_HZ[P.ARM_MEASURED_JS] * 1.3 + 1, (rid, rate)
        assert rate[P.ARM_MEASURED_JS] >= REMOTE_RATES_HZ[P.ARM_MEASURED_JS] * 0.5, (rid, rate)
        assert rate[P.SIM_TRUTH] <= REMOTE_RATES_HZ[P.SIM_TRUTH] * 1.3 + 1, (rid, rate)
        state = got[rid, P.OPERATING_STATE]
        assert state >= 0.9 * n, f"{rid}'s operating_state cut: {state} of {n}"
