"""The orbit view of a line of several conductors in Viser (issue 20, part 7): beside the line, before its first
tower, one panel per span showing its cross-section (the y-z plane, looking along the line, downwind +y to the
right, z up) at its worst point so far (`drawing.WorstSections`, as Rerun's orbit view), with every conductor's
trajectory there over the last TRAIL_S seconds, its position at rest in still air and its name.

    /sections/span_01                a frame facing the default camera (its points drawn PANEL_SCALE x true size)
    /sections/span_01/frame, /title  the panel's outline and "span 1 at 80 m (y-z, x4)"
    /sections/span_01/A ...          conductor A's trajectory (line segments), /A/rest its rest position
    /sections/span_01/ellipses/toye  every conductor's empirical galloping ellipse of a method (rea, toye, cigre),
                                     hung where the design check hangs it (`ellipse_check.span_ellipses`); one
                                     method shown at a time (`show_ellipses`, the GUI's "Ellipses")

Viser has one 3-D view, so the panels stand in the scene (at the attachment level, upwind of nothing: x < 0); the
GUI's "Look at the sections" button turns the camera to them.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from gallop_viz.analysis.ellipse_check import span_ellipses
from gallop_viz.analysis.trails import TRAIL_S
from gallop_viz.sinks import drawing
from solver import Frame, RunInfo

#: The panels are drawn this many times true size, PANEL_GAP_M apart [m of the scene].
PANEL_SCALE = 4.0
PANEL_GAP_M = 20.0
MAX_SPANS = 6
#: The ellipses shown first: Toye's double loop (the phases of the shipped cases gallop in two loops a span).
DEFAULT_ELLIPSES = "toye"
#: The vertical field of view the "Look at the sections" camera frames the panels in [deg] (a 16:9 page).
VIEW_FOV_DEG = 50.0
#: A quarter turn about z: the panel's local y (across the line) is the scene's +x, seen from -y.
_FACING = (math.cos(-math.pi / 4), 0.0, 0.0, math.sin(-math.pi / 4))


class SectionPanels:
    def __init__(self, scene: viser.SceneApi, info: RunInfo) -> None:
        g = self.g = info.geometry
        n_points = info.cells_per_span + 1
        self.scene = scene
        self.n_spans = min(g.n_spans, MAX_SPANS)
        self.tracker = drawing.WorstSections(g, n_points)
        self._all_rows, self._row_span = np.arange(g.n_rows), g.row_span
        self.y0, self.z0 = drawing.rest_shape_m(info, n_points)
        self.s = np.linspace(0.0, 1.0, n_points)
        dt = max(info.dt_s * info.every_steps, 1e-9)
        self.capacity = int(min(1000, max(16, math.ceil(TRAIL_S / dt))))
        self.ring = np.zeros((self.capacity, g.n_rows, 2))  # each row's (y, z) at its span's section
        self.n = 0
        # the panel: the conductors' rest positions from a quarter of the span to its middle (where galloping's
        # loops peak), with half the expected amplitude (half the REA envelope with wind) around them
        amplitude, _ = drawing.expected_amplitude_m(info, 0.0)
        y, z = self.y0[:, 0], self.z0[:, (n_points - 1) // 4 : (n_points - 1) // 2 + 1]
        self.centre = np.array([0.5 * (y.min() + y.max()), 0.5 * (z.min() + z.max())])
        self.half = np.array([0.5 * np.ptp(y) + 2.0, 0.5 * np.ptp(z)]) + max(0.5 * amplitude, 1.0)
        width = 2.0 * self.half[0] * PANEL_SCALE
        self.frames, self.trails, self.rest, self.titles = [], [], [], []
        self.ellipses: dict[str, list] = {}  # method -> a handle per span
        self._shown_point = np.full(g.n_spans, -1)
        for k in range(self.n_spans):
            x = -PANEL_GAP_M - (self.n_spans - k - 0.5) * (width + PANEL_GAP_M)
            node = f"/sections/span_{k + 1:02d}"
            self.frames.append(scene.add_frame(node, show_axes=False, position=(x, 0.0, 0.0), wxyz=_FACING))
            hy, hz = PANEL_SCALE * self.half
            box = np.array([[0, -hy, -hz], [0, hy, -hz], [0, hy, hz], [0, -hy, hz], [0, -hy, -hz]], dtype=float)
            scene.add_line_segments(f"{node}/frame", np.stack([box[:-1], box[1:]], axis=1), (150, 150, 150),
                                    thickness=1.0, thickness_units="screen")  # fmt: skip
            self.titles.append(scene.add_label(f"{node}/title", "", position=(0.0, -hy, hz + 0.5),
                                               anchor="bottom-left"))  # fmt: skip
            rows = np.flatnonzero(g.row_span == k)
            trails, rest = [], []
            for c in range(len(rows)):
                name, rgb = g.conductors[c].name, drawing.conductor_rgb(g, c)
                trails.append(scene.add_line_segments(f"{node}/{name}", np.zeros((1, 2, 3)), rgb, thickness=2.5,
                                                      thickness_units="screen", visible=False))  # fmt: skip
                rest.append(scene.add_label(f"{node}/{name}/rest", name, anchor="center-right"))
            self.trails.append(trails)
            self.rest.append(rest)
            for method, outlines in span_ellipses(info, k).items():
                segs = np.concatenate([np.stack([o[:-1], o[1:]], axis=1) for o in map(self.local, outlines)])
                handle = scene.add_line_segments(f"{node}/ellipses/{method}", segs, drawing.ELLIPSE_RGB[method],
                                                 thickness=1.5, thickness_units="screen", visible=False)  # fmt: skip
                self.ellipses.setdefault(method, []).append(handle)
        self._place_rest()
        self.show_ellipses(DEFAULT_ELLIPSES)

    def show_ellipses(self, method: str | None) -> None:
        """Show the ellipses of `method` ("rea", "toye", "cigre"; None: none) in every panel."""
        for m, handles in self.ellipses.items():
            for handle in handles:
                handle.visible = m == method

    def local(self, yz: np.ndarray) -> np.ndarray:
        """(..., 2) section points (y, z) [m] -> the panel's local (0, y, z) about its centre, drawn PANEL_SCALE x."""
        out = np.zeros((*yz.shape[:-1], 3))
        out[..., 1:] = PANEL_SCALE * (yz - self.centre)
        return out

    def _place_rest(self) -> None:
        """The rest markers and titles at each span's current section."""
        g, lengths = self.g, self.g.row_lengths_m
        for k in range(self.n_spans):
            p = int(self.tracker.point[k])
            if p == self._shown_point[k]:
                continue
            self._shown_point[k] = p
            rows = np.flatnonzero(g.row_span == k)
            for label, row in zip(self.rest[k], rows, strict=True):
                label.position = tuple(self.local(np.array([self.y0[row, 0], self.z0[row, p]])))
            at = self.s[p] * lengths[rows[0]]
            self.titles[k].text = f"span {k + 1} at {at:.0f} m (y-z, drawn x{PANEL_SCALE:g})"

    def update(self, f: Frame) -> None:
        """Track a frame (every frame, drawn or not)."""
        xyz = np.asarray(f.cable_xyz, dtype=float)
        worst = self.tracker.update(xyz[None])[0]  # (N,)
        self.ring[self.n % self.capacity] = xyz[self._all_rows, worst[self._row_span], 1:]
        self.n += 1

    def draw(self) -> None:
        """Redraw the trajectories (inside the caller's `server.atomic()`)."""
        if self.n < 2:
            return
        held = min(self.n, self.capacity)
        order = np.arange(self.n - held, self.n) % self.capacity
        path = self.local(self.ring[order])  # (T, R, 3)
        g = self.g
        for k in range(self.n_spans):
            for handle, row in zip(self.trails[k], np.flatnonzero(g.row_span == k), strict=True):
                handle.points = np.stack([path[:-1, row], path[1:, row]], axis=1)
                if not handle.visible:
                    handle.visible = True
        self._place_rest()

    def camera(self) -> tuple[np.ndarray, np.ndarray]:
        """(eye, look-at) [m] facing the panels from -y."""
        xs = [fr.position[0] for fr in self.frames]
        target = np.array([0.5 * (min(xs) + max(xs)), 0.0, 0.0])
        half = 0.5 * (max(xs) - min(xs)) + PANEL_SCALE * self.half[0] + PANEL_GAP_M
        half = max(half, PANEL_SCALE * self.half[1])
        distance = drawing.FRAME_MARGIN * half / math.tan(math.radians(0.5 * VIEW_FOV_DEG))
        return target + [0.0, -distance, 0.0], target
