"""The 3D scene of one robot: arm and forceps from its URDF, the RCM with trocar and pivot cone, the
shaft line, force arrows (estimated and, in simulation, true), the pivot setpoint's ghost, and the live
plots. Everything is read from the bridge's latest messages and sent to viser in one batch per frame.
"""

from __future__ import annotations

import io
import math
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot
import yourdfpy
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.model import pivot as pv
from pneuma.robot.model.actuators import ACTUATOR_NAMES
from pneuma.robot.model.forceps import R_TOOL_FORCEPS
from pneuma.robot.model.rotations import quat_wxyz, rot_seq
from pneuma.robot.node.latency import LatencyWindow
from pneuma.server.bridge import RobotLink
from pneuma.server.console import pivot_params
from pneuma.server.fixed_text import FixedText, escape
from pneuma.server.latency import observe_drawn
from pneuma.server.legibility import ARROW_SIZE, GRID_CELL_COLOR, GRID_SECTION_COLOR, arrow_points
from pneuma.server.urdf_pose import UrdfPoser
from viser.extras import ViserUrdf

STATUS_LINES = 4
"""The shared status: robot, state and link, faults and last event, gain and RCM."""
SCENE_HZ = 40.0
"""Scene updates per second: above the 30 Hz floor with margin for the host's stalls."""
PLOT_HZ = 4.0
"""Plot redraws per second: each sends the whole window, so they go much slower than the scene."""
PLOT_SAMPLE_HZ = 20.0
"""Plot points per second (a 10 s window is 200 points a series, some 150 KiB/s a page in all)."""
PLOT_WINDOW_S = 10.0
FORCE_SCALE_M_PER_N = 0.05
"""Arrow length per newton: a 1 N tip force is drawn 5 cm long, the scale of the instrument."""
SHAFT_LINE_M = 0.35
CONE_LENGTH_M = 0.12

EST_COLOR = (230, 80, 30)
TRUE_COLOR = (40, 110, 230)
GRASP_COLOR = (200, 40, 160)
GHOST_COLOR = (60, 190, 90)


def cone_mesh(half_angle_rad: float, length_m: float, n: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A cone with its apex at the origin opening along +y (the zero-pivot axis)."""
    r = length_m * math.tan(half_angle_rad)
    ring = [
        (r * math.cos(a), length_m, r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, n, endpoint=False)
    ]
    vertices = np.array([(0.0, 0.0, 0.0), *ring], dtype=np.float32)
    faces = np.array([(0, 1 + (i + 1) % n, 1 + i) for i in range(n)], dtype=np.uint32)
    return vertices, faces


@dataclass
class Frame:
    """One frame's worth of readings, taken from the bridge at once."""

    state: P.OperatingState | None
    arm: list[float] | None
    forceps: list[float] | None
    tool: P.CartesianPose | None
    rcm: list[float] | None
    pivot_sp: list[float] | None
    pivot_meas: list[float] | None
    rcm_error_m: float | None
    wrench: P.ForcepsWrench | None
    truth: P.SimTruth | None
    pressures: P.Pressures | None


def read_frame(link: RobotLink) -> Frame:
    """The commander's view of the robot (``RobotLink.view``: pivot and RCM only once registered),
    plus what only the scene draws: the tool's orientation, the wrench, the truth, the pressures."""
    v = link.view()
    return Frame(
        state=v.operating_state,
        arm=v.arm_js,
        forceps=v.forceps_js,
        tool=link.latest(P.TOOL_MEASURED_CP, P.CartesianPose),
        rcm=v.rcm_m,
        pivot_sp=v.pivot_setpoint,
        pivot_meas=v.pivot_measured,
        rcm_error_m=v.rcm_error_m,
        wrench=link.latest(P.FORCEPS_MEASURED_CF, P.ForcepsWrench),
        truth=link.latest(P.SIM_TRUTH, P.SimTruth),
        pressures=link.latest(P.PRESSURES, P.Pressures),
    )


def quat_to_matrix(wxyz: list[float]) -> np.ndarray:
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def urdf_cfg(names: tuple[str, ...], arm: list[float], forceps: list[float] | None) -> np.ndarray:
    """The URDF's actuated joints from the arm's q0..q5 and the forceps' (q1, q2, q3) of seed 000:
    the pitch link is q1, the jaws q2 +/- q3/2 (seed 000 eq. (1))."""
    fq = forceps if forceps is not None else [0.0, 0.0, 0.0]
    values = {f"q{i}": arm[i] for i in range(6)}
    values["forceps_phi1"] = fq[0]
    values["forceps_phi_gL"] = fq[1] + fq[2] / 2
    values["forceps_phi_gR"] = fq[1] - fq[2] / 2
    return np.array([values.get(n, 0.0) for n in names])


class RobotScene:
    """The shared scene and plots of one robot on its viser server."""

    def __init__(self, server: viser.ViserServer, link: RobotLink) -> None:
        self.server = server
        self.link = link
        self.frames_sent = 0
        self.plot_frames_sent = 0
        self.idle_ticks = 0
        """Scene periods skipped because no page was connected."""
        self.drawn_age = LatencyWindow()
        """Robot-to-scene: the age of the tool pose each frame drew, when it was sent (server/latency.py)."""
        self._stop = threading.Event()
        info = link.info
        assert info is not None, "the scene needs the robot's info"
        self.info = info
        sc = server.scene
        sc.set_up_direction("+z")
        sc.add_grid(
            "/grid", width=1.2, height=1.2, cell_size=0.05, position=(0.0, 0.5, -0.3), section_size=0.25,
            cell_color=GRID_CELL_COLOR, section_color=GRID_SECTION_COLOR,  # a projector's contrast
        )  # fmt: skip
        urdf = yourdfpy.URDF.load(io.StringIO(info.urdf))
        self.urdf = ViserUrdf(server, urdf, root_node_name="/robot")
        self.joint_names = self.urdf.get_actuated_joint_names()
        self.poser = UrdfPoser(self.urdf)
        """Moves the links (viser's ``update_cfg`` took ten times as long: server/urdf_pose.py)."""
        lim = pivot_params(info)
        vertices, faces = cone_mesh(lim.cone_half_angle_rad, CONE_LENGTH_M)
        self.rcm_marker = sc.add_icosphere("/rcm", radius=0.006, color=(220, 30, 30), visible=False)
        self.rcm_label = sc.add_label("/rcm/label", "RCM", position=(0.0, 0.0, 0.015))
        self.trocar = sc.add_cylinder(
            "/rcm/trocar",
            radius=0.008,
            height=0.03,
            color=(120, 120, 120),
            opacity=0.6,
            wxyz=quat_wxyz(rot_seq("X", [math.pi / 2])),
        )
        self.cone = sc.add_mesh_simple(
            "/rcm/cone", vertices, faces, color=(240, 200, 40), opacity=0.18, side="double"
        )
        self.shaft_line = sc.add_line_segments(
            "/shaft_line", np.zeros((1, 2, 3), dtype=np.float32), (90, 90, 90), thickness=2.0
        )
        self.ghost_line = sc.add_line_segments(
            "/ghost/shaft", np.zeros((1, 2, 3), dtype=np.float32), GHOST_COLOR, thickness=4.0, visible=False
        )
        self.ghost_tip = sc.add_icosphere(
            "/ghost/tip", radius=0.004, color=GHOST_COLOR, opacity=0.5, visible=False
        )
        self.force_est = sc.add_arrows(
            "/force/estimated",
            np.zeros((1, 2, 3), dtype=np.float32),
            EST_COLOR,
            **ARROW_SIZE,
        )
        self.force_true = sc.add_arrows(
            "/force/true",
            np.zeros((1, 2, 3), dtype=np.float32),
            TRUE_COLOR,
            **ARROW_SIZE,
            visible=False,
        )
        self.grasp_arrow = sc.add_arrows(
            "/force/grasp",
            np.zeros((1, 2, 3), dtype=np.float32),
            GRASP_COLOR,
            **ARROW_SIZE,
        )
        self.force_label = sc.add_label("/force/label", "")
        self._force_text = ""
        # ---- shared GUI: status and plots (seen by operators and monitors alike)
        g = server.gui
        self.status = FixedText(g, STATUS_LINES, order=0)
        self.status.set("<b>connecting...</b>")
        n = int(PLOT_WINDOW_S * PLOT_SAMPLE_HZ)
        self._t: deque[float] = deque(maxlen=n)
        self._series: dict[str, deque[float]] = {}
        self._plots: list[tuple[viser.GuiUplotHandle, list[str]]] = []
        self._t0 = time.monotonic()
        folder = g.add_folder("Plots", order=100)
        with folder:
            self.plot_force = self._plot(
                "Tip force (N): estimated vs true",
                [
                    ("est fy", EST_COLOR, None),
                    ("true fy", TRUE_COLOR, None),
                    ("est fz", EST_COLOR, [6, 3]),
                    ("true fz", TRUE_COLOR, [6, 3]),
                ],
            )
            self.plot_pivot = self._plot(
                "Pivot tracking error (deg, mm)",
                [
                    ("yaw", (200, 60, 60), None),
                    ("pitch", (60, 60, 200), None),
                    ("rcm mm", (90, 90, 90), [4, 4]),
                ],
            )
            names = [f"{a} a" for a in self._pressure_names()]
            palette = [
                (31, 119, 180),
                (255, 127, 14),
                (44, 160, 44),
                (214, 39, 40),
                (148, 103, 189),
                (140, 86, 75),
                (227, 119, 194),
                (127, 127, 127),
                (188, 189, 34),
                (23, 190, 207),
                (0, 0, 0),
            ]
            self.plot_pressure = self._plot(
                "Chamber pressures (kPa gauge)",
                [(nm, palette[i % len(palette)], None) for i, nm in enumerate(names)],
            )
        self._thread = threading.Thread(target=self._run, name=f"pneuma-scene-{link.id}", daemon=True)

    def _pressure_names(self) -> list[str]:
        return list(ACTUATOR_NAMES)

    def _plot(
        self, title: str, series: list[tuple[str, tuple[int, int, int], list[int] | None]]
    ) -> viser.GuiUplotHandle:
        x = np.zeros(2)
        data = (x, *[np.zeros(2) for _ in series])
        cfg: list[uplot.Series] = [uplot.Series(label="t (s)")]
        for label, color, dash in series:
            s = uplot.Series(label=label, stroke=f"rgb{color}", width=1.5)
            if dash:
                s["dash"] = tuple(float(x) for x in dash)
            cfg.append(s)
            self._series[f"{title}/{label}"] = deque(maxlen=self._t.maxlen)
        handle = self.server.gui.add_uplot(
            data, tuple(cfg), title=title, aspect=1.6, scales={"x": uplot.Scale(time=False)}
        )
        self._plots.append((handle, [f"{title}/{label}" for label, _, _ in series]))
        return handle

    # ---------------------------------------------------------------------------------- run
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def _run(self) -> None:
        period = 1.0 / SCENE_HZ
        plot_every = max(1, round(SCENE_HZ / PLOT_HZ))
        next_due = time.monotonic()
        while not self._stop.is_set():
            if not self.watched():  # nobody watches: nothing read, drawn or sent
                self.idle_ticks += 1
                next_due = time.monotonic()
                self._stop.wait(period)
                continue
            try:
                f = read_frame(self.link)
                with self.server.atomic():
                    self.update(f)
                    if self.frames_sent % plot_every == 0:
                        self.update_plots()
                self.server.flush()
                observe_drawn(self.link, f.tool, self.drawn_age)
            except Exception as exc:  # a bad frame must not end the scene
                print(f"pneuma server: scene {self.link.id}: {exc!r}", flush=True)
            next_due = max(next_due + period, time.monotonic() - period)
            self._stop.wait(max(0.0, next_due - time.monotonic()))

    def watched(self) -> bool:
        """Whether any page is connected (viser lists a client from its first camera report): the
        scene computes frames only then, once each whatever the number of pages (server/fanout.py)."""
        return bool(self.server.get_clients())

    def update(self, f: Frame) -> None:
        """Move everything to the frame's readings (called inside one atomic batch)."""
        self.frames_sent += 1
        if f.arm is not None:
            self.poser.update(urdf_cfg(self.joint_names, f.arm, f.forceps))
        self._update_status(f)
        rcm = f.rcm
        self.rcm_marker.visible = rcm is not None
        self.trocar.visible = self.cone.visible = self.rcm_label.visible = rcm is not None
        if rcm is not None:
            at = np.array(rcm)
            self.rcm_marker.position = at
            for h in (self.trocar, self.cone):
                h.position = at
            self.rcm_label.position = (rcm[0], rcm[1], rcm[2] + 0.015)
        if f.tool is None:
            return
        p_tip = np.array(f.tool.position)
        R_tip = quat_to_matrix(f.tool.orientation)
        axis = R_tip[:, 1]
        self.shaft_line.points = np.array([[p_tip, p_tip - SHAFT_LINE_M * axis]], dtype=np.float32)
        ghost = f.pivot_sp is not None and rcm is not None
        self.ghost_line.visible = self.ghost_tip.visible = ghost
        if ghost:
            assert f.pivot_sp is not None and rcm is not None
            g_tip, g_R = pv.tip_pose(np.array(rcm), pv.PivotPose.from_array(f.pivot_sp))
            self.ghost_line.points = np.array([[g_tip, g_tip - SHAFT_LINE_M * g_R[:, 1]]], dtype=np.float32)
            self.ghost_tip.position = tuple(g_tip)
        R_base_forceps = R_tip @ R_TOOL_FORCEPS
        text = []
        if f.wrench is not None:
            fe = R_base_forceps @ np.array(f.wrench.force)
            self.force_est.points = arrow_points(p_tip, fe, FORCE_SCALE_M_PER_N)  # server/legibility.py
            text.append(f"est {np.linalg.norm(fe):.2f} N")
            side = R_tip[:, 0]
            g = f.wrench.grasp_force + 0.0  # no "-0.00"
            self.grasp_arrow.points = arrow_points(p_tip + 0.004 * side, g * side, FORCE_SCALE_M_PER_N)
            text.append(f"grasp {g:.2f} N")
        self.force_true.visible = f.truth is not None
        if f.truth is not None:
            ft = R_base_forceps @ np.array(f.truth.jig_force)
            self.force_true.points = arrow_points(p_tip, ft, FORCE_SCALE_M_PER_N)
            text.append(f"true {np.linalg.norm(ft):.2f} N (grasp {f.truth.grasp_force:.2f})")
        label = " | ".join(text)
        self.force_label.position = tuple(p_tip + np.array([0.0, 0.0, 0.03]))
        if label != self._force_text:
            self.force_label.text = label
            self._force_text = label
        if self.frames_sent % max(1, round(SCENE_HZ / PLOT_SAMPLE_HZ)) == 0:
            self._sample(f)

    def _update_status(self, f: Frame) -> None:
        """The shared status, four lines high whatever it says; the age of a stale link in whole
        seconds (in tenths it changed the status at every frame)."""
        st = f.state
        age = self.link.age_s()
        if st is None:
            self.status.set("<b>robot not heard yet</b>")
            return
        if self.link.fresh:
            fresh = "live"
        else:
            fresh = "offline" if age is None else f"STALE ({age:.0f} s)" if age >= 1.0 else "STALE (<1 s)"
        faults = ", ".join(st.faults) if st.faults else "none"
        e = escape
        self.status.set(
            f"<b>{e(self.link.id)}</b> · {e(st.io)} · {e(st.instrument.value)}",
            f"state <b>{e(st.state.value)}</b> · mode <b>{e(st.mode.value)}</b> · link {fresh}",
            f"faults: {e(faults)} · last event: {e(st.last_event or '-')}",
            f"haptic gain {st.haptic_gain:.2f} (limit {st.haptic_gain_max:.2f}) · "
            f"RCM {'registered' if st.rcm_registered else 'not registered'}",
        )

    def _sample(self, f: Frame) -> None:
        self._t.append(time.monotonic() - self._t0)
        s = self._series
        fe = f.wrench.force if f.wrench is not None else [math.nan] * 3
        ft = f.truth.jig_force if f.truth is not None else [math.nan] * 3
        t_force = "Tip force (N): estimated vs true"
        for key, v in (("est fy", fe[1]), ("true fy", ft[1]), ("est fz", fe[2]), ("true fz", ft[2])):
            s[f"{t_force}/{key}"].append(v)
        t_piv = "Pivot tracking error (deg, mm)"
        if f.pivot_sp is not None and f.pivot_meas is not None:
            e = [math.degrees(a - b) for a, b in zip(f.pivot_sp[:2], f.pivot_meas[:2], strict=True)]
            rcm_mm = 1000.0 * (f.rcm_error_m or 0.0)
        else:
            e, rcm_mm = [math.nan, math.nan], math.nan
        for key, v in (("yaw", e[0]), ("pitch", e[1]), ("rcm mm", rcm_mm)):
            s[f"{t_piv}/{key}"].append(v)
        t_p = "Chamber pressures (kPa gauge)"
        rows = f.pressures.gauge_pa if f.pressures is not None else None
        for i, name in enumerate(self._pressure_names()):
            v = rows[i][0] / 1e3 if rows is not None and i < len(rows) else math.nan
            s[f"{t_p}/{name} a"].append(v)

    def update_plots(self) -> None:
        if len(self._t) < 2:
            return
        self.plot_frames_sent += 1
        t = np.array(self._t)
        for handle, keys in self._plots:
            handle.data = (t, *[np.array(self._series[k]) for k in keys])
