"""Viser sink: the line as a live 3-D scene in the browser, with playback and plot controls.

Scene (metres, z up, MODEL.md section 7), under one frame `/line`; the GUI's vertical exaggeration
scales the heights of its points (about z = 0, the attachment level: `drawing.exaggerate_scene`):

    /line/ground                     the ground, 30 m below the attachment level
    /line/towers, /line/cross_arms   static line segments
    /line/cable/span_01 ...          one polyline per span; red while the cable is slack
    /line/A/span_01 ...              on a line of several conductors: one polyline per conductor and span,
                                     their names, and the closest pair joined and labelled with its
                                     distance (`gallop_viz.viser.conductors`)
    /line/strings                    the N - 1 suspension strings (they swing)
    /line/wind, /line/wind/label     an arrow at the line's start pointing +y, with the wind speed
                                     (only when the run has wind)
    /line/ellipse/span_01 ...        the last TRAIL_S seconds of the path of each span's worst point
                                     (trails.Trails; hidden until there is out-of-plane motion)
    /line/twist                      a [torsion] run's twist: a marker across span 1 at mid-span turned by the
                                     twist, beside a "Twist" GUI folder with its readouts and plot
                                     (`gallop_viz.viser.twist`)

GUI: pause/play and simulation speed (they drive the shared `Pacer`, so pausing holds the run),
time readout and progress, tension readout and a uPlot of tension [N] against time [s], the
scenario's key numbers, vertical exaggeration and a horizontal-motion exaggeration (the 2-D
model's motion along the line is centimetres on a 320 m span). After the run a time slider
scrubs through the frames kept in memory.

Live updates are latest-frame-wins: `write` keeps the newest frame and redraws at most `fps`
times per wall second, so a slow browser never holds the solver back. With a recorder
(`record_path`), every frame is drawn and timed into a `.viser` playback file instead.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import viser

from gallop_viz.analysis.trails import Trails
from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import Sink
from gallop_viz.sinks.pacing import Pacer, speed_label
from gallop_viz.viser.conductors import Rows, exaggerate_y_about, polyline_segments
from gallop_viz.viser.plots import time_plot
from gallop_viz.viser.sections import SectionPanels
from gallop_viz.viser.twist import TwistView
from solver import Frame, RunInfo, RunStats

#: Speeds offered in the GUI (None = as fast as possible).
GUI_SPEEDS: tuple[float | None, ...] = (1.0, 10.0, None)
#: Frames kept for the post-run time slider (thinned by two whenever full).
HISTORY_MAX = 2000
#: Points kept in the live tension plot (thinned the same way).
PLOT_MAX = 4000


__all__ = ["ViserSink", "polyline_segments"]


class _Thinned:
    """An append-only list that keeps at most `cap` items by dropping every other one when full."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.stride = 1
        self.items: list = []
        self._n = 0

    def append(self, item) -> None:
        if self._n % self.stride == 0:
            self.items.append(item)
            if len(self.items) > self.cap:
                self.items = self.items[::2]
                self.stride *= 2
        self._n += 1


class ViserSink(Sink):
    """Draws a run into a running `viser.ViserServer` (the caller owns and stops the server)."""

    def __init__(
        self,
        server: viser.ViserServer,
        pacer: Pacer | None = None,
        fps: float = 30.0,
        record_path: str | Path | None = None,
    ) -> None:
        self.server = server
        self.pacer = pacer
        self.min_interval_s = 1.0 / fps
        self.record_path = Path(record_path) if record_path else None
        self.frames_drawn = 0
        self._lock = threading.RLock()
        self._latest: Frame | None = None
        self._shown: Frame | None = None
        self._last_draw = -1e9
        self._last_plot = -1e9
        self._serializer = None
        self._last_rec_t: float | None = None
        self._history = _Thinned(HISTORY_MAX)
        self._plot = _Thinned(PLOT_MAX)
        self._twist: TwistView | None = None  # made at the first frame with the twist ([torsion])
        self.finished = False

    # -- scene and GUI ----------------------------------------------------------------------------
    def begin(self, info: RunInfo) -> None:
        self.info = info
        g, scene, server = info.geometry, self.server.scene, self.server
        n_pts = info.cells_per_span + 1
        server.gui.configure_theme(control_width="medium", show_share_button=False)
        scene.set_up_direction("+z")
        eye, target = drawing.home_camera(g, distance=0.6)
        server.initial_camera.position = tuple(eye)
        server.initial_camera.look_at = tuple(target)
        server.initial_camera.up = (0.0, 0.0, 1.0)
        server.initial_camera.far = 20.0 * g.length_m
        root = scene.add_frame("/line", show_axes=False)
        self._root = root
        length = g.length_m
        self._ground = scene.add_grid(
            "/line/ground",
            width=length + 80.0,
            height=80.0,
            plane="xy",
            cell_size=10.0,
            section_size=g.span_m / 4,
            position=(0.5 * length, 0.0, g.ground_z),
            plane_color=drawing.GROUND_RGB,
            plane_opacity=0.9,
            cell_color=(120, 140, 100),
            section_color=(90, 110, 70),
            fade_distance=4.0 * length,
            shadow_opacity=0.0,
        )
        self._static = [  # (handle, its segments at true size): redrawn when the vertical scale changes
            (scene.add_line_segments("/line/towers", segs, drawing.TOWER_RGB, thickness=1.5, thickness_units="screen"),
             segs)
            for segs in [drawing.tower_segments(g)]
        ] + [
            (scene.add_line_segments("/line/cross_arms", segs, drawing.ARM_RGB, thickness=3.0,
                                     thickness_units="screen"), segs)
            for segs in [drawing.arm_segments(g)]
        ]  # fmt: skip
        self._rows = Rows(scene, g, n_pts, info)
        self._cables = self._rows.handles
        self._strings = None
        segs = self._rows.strings_initial()
        if segs is not None:
            self._strings = scene.add_line_segments(
                "/line/strings", segs, drawing.STRING_RGB, thickness=4.0, thickness_units="screen"
            )
        arrow = drawing.wind_arrow(info)
        if arrow is not None:
            origin, vector, label = arrow
            scene.add_arrows(
                "/line/wind",
                np.stack([origin, origin + vector])[None],
                drawing.WIND_RGB,
                shaft_radius=0.6,
                head_radius=1.6,
                head_length=5.0,
            )
            scene.add_label("/line/wind/label", label, position=tuple(origin + vector + [0.0, 2.0, 2.0]))
        self.trails = Trails(info)
        self._trail_lines = [
            scene.add_line_segments(
                "/line/ellipse/" + self._rows_path(k),
                np.zeros((1, 2, 3)),
                drawing.TRAIL_RGB,
                thickness=2.0,
                thickness_units="screen",
                visible=False,
            )
            for k in range(g.n_rows)
        ]
        self._sections = SectionPanels(scene, info) if g.conductors else None
        self._build_gui(info)
        if self.record_path is not None:
            self._serializer = server.get_scene_serializer()

    def _rows_path(self, row: int) -> str:
        """The trail's node of a row: span_01 on a line of one conductor, A/span_01 on a line of several."""
        g = self.info.geometry
        span = f"span_{int(g.row_span[row]) + 1:02d}"
        return f"{g.conductors[int(g.row_conductor[row])].name}/{span}" if g.conductors else span

    def _build_gui(self, info: RunInfo) -> None:
        gui = self.server.gui
        with gui.add_folder("Playback"):
            self._pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=self.pacer is None)
            labels = [speed_label(s) for s in GUI_SPEEDS]
            current = speed_label(self.pacer.speed) if self.pacer else "as fast as possible"
            if current not in labels:
                labels.insert(0, current)
            self._speed_by_label = {speed_label(s): s for s in GUI_SPEEDS}
            if self.pacer is not None:
                self._speed_by_label[current] = self.pacer.speed
            self._speed = gui.add_dropdown(
                "Speed", labels, initial_value=current, disabled=self.pacer is None, hint="simulated time per wall time"
            )
            self._time = gui.add_text("Time", f"0.000 s of {info.t_end_s:.2f} s", disabled=True)
            self._progress = gui.add_progress_bar(0.0, animated=False)
            self._scrub = gui.add_slider(
                "Show t [s]", 0.0, max(info.t_end_s, 1e-9), 0.01, 0.0, disabled=True, hint="after the run: scrub"
            )
        with gui.add_folder("Tension"):
            sections = getattr(info, "sections", ())
            label = "Highest section tension [N]" if sections else "Tension [N]"
            # the plot shows the largest section's tension: its static line is the largest static one
            self._static_kN = max([sec.static_tension_N for sec in sections] or [info.static_tension_N]) / 1e3
            self._tension = gui.add_number(label, 0.0, disabled=True, step=0.1)
            self._state = gui.add_text("Cable", "-", disabled=True)
            self._closest = self._gap_plot = None
            if self._rows.clearance is not None:
                self._closest = gui.add_text("Closest pair", "-", disabled=True, hint="true distance [m]")
                self._gap_plot = time_plot(gui, "closest pair of conductors [m]", (np.zeros(1), np.zeros(1)),
                                           (("closest [m]", "#e60082", 2),))  # fmt: skip
            start = (np.zeros(1), np.zeros(1), np.full(1, self._static_kN))
            self._uplot = time_plot(gui, "horizontal tension [kN]", start,
                                    (("T [kN]", "#1946aa", 2), ("static", "#999999", 1)))  # fmt: skip
        with gui.add_folder("View"):
            self._vscale = gui.add_slider("Vertical x", 1.0, 20.0, 0.5, 1.0, hint="exaggerate heights")
            self._hscale = gui.add_slider("Along-line motion x", 1.0, 200.0, 1.0, 1.0, hint="exaggerate x-motion")
            self._yscale = gui.add_slider(
                "Out-of-plane x", 1.0, 20.0, 0.5, 1.0, hint="exaggerate the motion across the line (y)"
            )
        if self._sections is not None:
            with gui.add_folder("Sections"):
                gui.add_markdown("Each span's cross-section at its worst point, beside the line (x < 0).")
                choices = {"none": None, "REA": "rea", "Toye": "toye", "CIGRE": "cigre"}
                shown = gui.add_dropdown("Ellipses", list(choices), initial_value="Toye",
                                         hint="the empirical galloping ellipses in the sections")  # fmt: skip
                shown.on_update(lambda _: self._sections.show_ellipses(choices[shown.value]))
                look = gui.add_button("Look at the sections")
                back = gui.add_button("Back to the line")
            look.on_click(lambda event: self._look(event.client, *self._sections.camera()))
            back.on_click(lambda event: self._look(event.client, *drawing.home_camera(info.geometry, distance=0.6)))
        with gui.add_folder("Scenario", expand_by_default=False):
            rows = "\n".join(f"| {k} | {v} |" for k, v in drawing.scenario_lines(info))
            gui.add_markdown(f"{info.description}\n\n| | |\n|---|---|\n{rows}")
        self._pause.on_click(lambda _: self._toggle_pause())
        self._speed.on_update(lambda _: self._set_speed())
        self._vscale.on_update(lambda _: self._set_vscale())
        self._hscale.on_update(lambda _: self._redraw())
        self._yscale.on_update(lambda _: self._redraw())
        self._scrub.on_update(lambda _: self._scrub_to(self._scrub.value))

    # -- GUI callbacks (viser's threads) ----------------------------------------------------------
    @staticmethod
    def _look(client, eye, target) -> None:
        if client is not None:  # the position first: setting it moves the look-at point along
            client.camera.position = tuple(eye)
            client.camera.look_at = tuple(target)

    def _toggle_pause(self) -> None:
        if self.pacer is None or self.finished:
            return
        if self.pacer.paused:
            self.pacer.resume()
            self._pause.label, self._pause.icon = "Pause", viser.Icon.PLAYER_PAUSE
        else:
            self.pacer.pause()
            self._pause.label, self._pause.icon = "Play", viser.Icon.PLAYER_PLAY

    def _set_speed(self) -> None:
        if self.pacer is not None:
            self.pacer.set_speed(self._speed_by_label.get(self._speed.value, 1.0))

    def _set_vscale(self) -> None:
        """Heights drawn x "Vertical x": the static scene at once, the moving parts at the next draw (viser's
        frame scale does not reach a frame's children in the page, so the points themselves are scaled)."""
        v = float(self._vscale.value)
        with self.server.atomic():
            for handle, segs in self._static:
                handle.points = drawing.exaggerate_scene(segs, v, 1.0)
            x, y, _ = self._ground.position
            self._ground.position = (x, y, v * self.info.geometry.ground_z)
            self._rows.set_vertical(v)
        self._redraw()

    def _redraw(self) -> None:
        with self._lock:
            if self._shown is not None:
                self._draw(self._shown)

    def _scrub_to(self, t_s: float) -> None:
        if not self.finished:
            return
        frames = self._history.items
        if frames:
            i = int(np.argmin([abs(f.t_s - t_s) for f in frames]))
            with self._lock:
                self._draw(frames[i])

    # -- drawing ------------------------------------------------------------------------------------
    def _draw(self, f: Frame) -> None:
        h = float(self._hscale.value)
        y = float(self._yscale.value)
        v = float(self._vscale.value)
        rows = self._rows
        with self.server.atomic():
            rows.draw(f, h, y, v)
            if self._strings is not None:
                self._strings.points = drawing.exaggerate_scene(rows.strings_drawn(f, h, y), v, 1.0)
            if self._closest is not None:
                self._closest.value = rows.clearance.text
            if self._sections is not None:
                self._sections.draw()
            if self._twist is not None:
                self._twist.draw(f, h, y, v)
            if self.trails.moving:
                for k, (handle, pts) in enumerate(zip(self._trail_lines, self.trails.points(), strict=True)):
                    if len(pts) > 1:
                        pts = drawing.exaggerate_scene(exaggerate_y_about(pts, y, rows.y0[k]), v, 1.0)
                        handle.points = polyline_segments(pts)
                        if not handle.visible:
                            handle.visible = True
            self._time.value = f"{f.t_s:.3f} s of {self.info.t_end_s:.2f} s"
            self._tension.value = round(f.tension_N, 1)
            self._state.value = "SLACK (T = 0)" if f.slack else "taut"
        self._shown = f
        self.frames_drawn += 1

    def _update_plot(self) -> None:
        pts = self._plot.items
        t = np.array([p[0] for p in pts])
        tension_kN = np.array([p[1] for p in pts]) / 1e3
        self._uplot.data = (t, tension_kN, np.full(len(pts), self._static_kN))
        if self._gap_plot is not None:
            gaps = [p for p in pts if p[2] is not None]
            if gaps:
                self._gap_plot.data = (np.array([p[0] for p in gaps]), np.array([p[2] for p in gaps]))
        self._progress.value = 100.0 * min(1.0, t[-1] / max(self.info.t_end_s, 1e-12))
        if self._twist is not None:
            self._twist.update_plot()

    # -- frames -------------------------------------------------------------------------------------
    def write(self, frame: Frame) -> None:
        self._history.append(frame)
        gap = None if frame.clearance_m is None or not np.size(frame.clearance_m) else float(np.min(frame.clearance_m))
        self._plot.append((frame.t_s, frame.tension_N, gap))
        now = time.monotonic()
        with self._lock:
            if frame.twist_deg is not None:
                if self._twist is None:
                    self._twist = TwistView(self.server, self._rows.x_ref[0], float(self._rows.y0[0, 0]))
                self._twist.add(frame)
            self.trails.update(frame)
            if self._sections is not None:
                self._sections.update(frame)
            self._latest = frame
            if self._serializer is not None:
                self._draw(frame)
                if self._last_rec_t is not None:
                    self._serializer.insert_sleep(max(0.0, frame.t_s - self._last_rec_t))
                self._last_rec_t = frame.t_s
                self._last_draw = now
            elif now - self._last_draw >= self.min_interval_s:
                self._draw(frame)
                self._last_draw = now
        if now - self._last_plot >= 0.25:
            self._update_plot()
            self._last_plot = now

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        with self._lock:
            if self._latest is not None and self._shown is not self._latest:
                self._draw(self._latest)
            if self._plot.items:
                self._update_plot()
            self.finished = True
        self._pause.disabled = True
        self._speed.disabled = True
        if self._latest is not None:
            self._scrub.value = self._latest.t_s
            self._scrub.disabled = False
        if self._serializer is not None:
            data = self._serializer.serialize()
            self._serializer = None
            self.record_path.write_bytes(data)
