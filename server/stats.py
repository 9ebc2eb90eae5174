"""``GET /api/stats``: how the console keeps up with each robot, and what it dropped or refused from
Zenoh (messages per robot and reason, liveliness announcements per reason)."""

from __future__ import annotations

from collections.abc import Mapping

from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.server.bridge import Bridge
from pneuma.server.latency import latencies
from pneuma.server.viewer import Viewer


def console_stats(bridge: Bridge, viewers: Mapping[str, Viewer]) -> P.ConsoleStats:
    robots = {}
    for rid, link in list(bridge.links.items()):
        viewer = viewers.get(rid)
        applied, scene, warning = latencies(link, None if viewer is None else viewer.scene.drawn_age)
        robots[rid] = P.RobotStats(
            scene_frames=None if viewer is None else viewer.scene.frames_sent,
            plot_frames=None if viewer is None else viewer.scene.plot_frames_sent,
            pages=None if viewer is None else len(viewer.pages),
            stream_max_gap_s=link.stream_max_gap_s,
            robot_timing=link.latest(P.TIMING, P.Timing),
            dropped=link.dropped(),
            last_drop=link.last_drop,
            input_to_applied=applied,
            robot_to_scene=scene,
            latency_warning=warning,
        )
    zenoh = P.ZenohStats(
        robots_listed=len(robots),
        robots_pending=len(bridge.pending),
        max_robots=bridge.limits.max_robots,
        refused=bridge.refused(),
    )
    return P.ConsoleStats(robots=robots, zenoh=zenoh)
