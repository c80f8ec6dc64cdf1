"""The conductor's twist in the Viser scene (issue 21, a run with [torsion]; `Frame.twist_deg`):

    /line/twist          a segment across the conductor at mid-span of span 1 (of the first conductor), turned by
                         twist_mid_deg in the y-z plane (`analysis.twist.twist_marker`: the windward end rises for a
                         nose-up twist), TWIST_MARKER_M x the drawing's largest exaggeration long, its angle true
    /line/twist_label    "twist +0.42 deg" beside it (the marker is small at true size on a 300 m span)
    GUI "Twist"          the frame's largest |twist| and mid-span twist [deg], and a uPlot of both against time

Made at the first frame that carries the twist (a RunInfo does not say whether the run has [torsion]).
"""

from __future__ import annotations

import numpy as np
import viser

from gallop_viz.analysis.twist import TWIST_MARKER_M, twist_marker
from gallop_viz.viser.plots import time_plot
from solver import Frame

TWIST_RGB = (230, 120, 0)
MARKER_PX = 4.0
#: Points kept in the twist plot (every other one dropped when full).
PLOT_MAX = 4000


class TwistView:
    """The twist marker, readouts and plot; `add(frame)` per frame, `draw` inside `server.atomic()`."""

    def __init__(self, server: viser.ViserServer, x_ref: np.ndarray, y0: float) -> None:
        self.x_ref, self.y0 = x_ref, y0  # row 0's chord x (P,) and attachment across the line [m]
        self.marker = server.scene.add_line_segments(
            "/line/twist", np.zeros((1, 2, 3)), TWIST_RGB, thickness=MARKER_PX, thickness_units="screen"
        )
        self.label = server.scene.add_label("/line/twist_label", "", anchor="bottom-left")
        gui = server.gui
        with gui.add_folder("Twist"):
            self.largest = gui.add_number("Largest |twist| [deg]", 0.0, disabled=True, step=0.01)
            self.mid = gui.add_number("Mid-span 1 [deg]", 0.0, disabled=True, step=0.01, hint="nose-up +")
            series = (("largest |twist| [deg]", "#e67800", 2), ("mid-span 1 [deg]", "#1946aa", 1))
            self.plot = time_plot(gui, "twist [deg]", (np.zeros(1), np.zeros(1), np.zeros(1)), series)
        self._rows: list[tuple[float, float, float]] = []
        self._stride, self._n = 1, 0

    def add(self, f: Frame) -> None:
        """Keep the frame's twist for the plot (thinned by two whenever PLOT_MAX are held)."""
        if self._n % self._stride == 0:
            self._rows.append((f.t_s, f.twist_max_deg, f.twist_mid_deg))
            if len(self._rows) > PLOT_MAX:
                self._rows, self._stride = self._rows[::2], 2 * self._stride
        self._n += 1

    def marker_segment(self, f: Frame, along: float, across: float, vertical: float) -> np.ndarray:
        """(1, 2, 3) the marker as drawn: centred on span 1's mid-span point placed as the cable is drawn (along-line
        motion about the chord, across about y0, heights x `vertical`), its length x the largest factor."""
        pts = f.cable_xyz[0]
        p = len(pts)
        c = pts[p // 2] if p % 2 else 0.5 * (pts[p // 2 - 1] + pts[p // 2])
        x_ref = self.x_ref[p // 2] if p % 2 else 0.5 * (self.x_ref[p // 2 - 1] + self.x_ref[p // 2])
        drawn = np.array([x_ref + along * (c[0] - x_ref), self.y0 + across * (c[1] - self.y0), vertical * c[2]])
        return twist_marker(drawn[None], np.array([f.twist_mid_deg]), TWIST_MARKER_M * max(across, vertical))

    def draw(self, f: Frame, along: float, across: float, vertical: float) -> None:
        if f.twist_deg is None:
            return
        seg = self.marker_segment(f, along, across, vertical)
        self.marker.points = seg
        self.label.text = f"twist {f.twist_mid_deg:+.2f} deg"
        self.label.position = tuple(seg[0].max(axis=0))  # above the marker's higher end
        self.largest.value = round(f.twist_max_deg, 3)
        self.mid.value = round(f.twist_mid_deg, 3)

    def update_plot(self) -> None:
        if self._rows:
            t, top, mid = (np.array(c) for c in zip(*self._rows, strict=True))
            self.plot.data = (t, top, mid)

    @property
    def series(self) -> np.ndarray:
        """(n, 3) the plot's rows: t [s], largest |twist|, mid-span twist [deg]."""
        return np.array(self._rows).reshape(-1, 3)
