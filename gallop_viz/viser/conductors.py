"""The Viser scene of a line's rows (issue 20, part 7): one polyline per row of a frame's cable (a span of a
conductor), each conductor's colour and width, and on a line of several conductors their names and the segment
joining the closest pair, labelled with its distance.

    /line/cable/span_01 ...          a line of one conductor (as before several existed)
    /line/A/span_01 ...              conductor A's span 1 on a line of several (earth wires thinner, dark grey)
    /line/A/name                     its name, beside the first tower's attachment
    /line/clearance                  the segment joining the closest pair at the frame shown
    /line/clearance_label            "A-B 1.92 m": the pair and its true distance (the exaggeration aside)
    /line/spacers                    the interphase spacers (`RunInfo.spacers`), drawn as their conductors are

The out-of-plane exaggeration scales each row's motion across the line about its own attachment (`y0`), so the
conductors stay on their arms; on a line of one conductor that is about y = 0, as before.
"""

from __future__ import annotations

import numpy as np
import viser

from gallop_viz.sinks import drawing
from solver import Frame, LineGeometry
from solver.run.clearance import pairs

#: Line widths on screen [px] of a phase's cable (earth wires: drawing.EARTH_WIRE_WIDTH of it) and of the clearance.
CABLE_PX = 3.0
CLEARANCE_PX = 2.5


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(K, 3) polyline -> (K - 1, 2, 3) segments for `add_line_segments`."""
    return np.stack([points[:-1], points[1:]], axis=1)


def exaggerate_y_about(xyz: np.ndarray, factor: float, y0) -> np.ndarray:
    """Points with their displacement across the line from y0 (broadcast against xyz[..., 1]) times `factor`
    (`drawing.exaggerate_y` when y0 is 0)."""
    if factor == 1.0:
        return xyz
    out = np.array(xyz, dtype=float, copy=True)
    out[..., 1] = y0 + factor * (out[..., 1] - y0)
    return out


def row_path(g: LineGeometry, row: int) -> str:
    """The scene node of a row's cable."""
    span = f"span_{int(g.row_span[row]) + 1:02d}"
    return f"/line/{g.conductors[int(g.row_conductor[row])].name}/{span}" if g.conductors else f"/line/cable/{span}"


class Rows:
    """The cables of a line's rows in a Viser scene; `draw(cable, slack)` moves them (inside `server.atomic()`)."""

    def __init__(self, scene: viser.SceneApi, g: LineGeometry, n_points: int, info=None) -> None:
        self.g, self.info = g, info
        self.x_ref = np.tile(drawing.chord_x(g, n_points), (g.n_conductors, 1))  # (R, P)
        off = g.row_offset_m
        self.y0 = off[:, 1:2]  # (R, 1) each row's attachment across the line
        self.rgb = [np.array(drawing.conductor_rgb(g, int(c)), dtype=np.uint8) for c in g.row_conductor]
        self._slack_drawn = False
        self.handles = []
        for row in range(g.n_rows):
            flat = np.zeros((n_points, 3))
            flat[:, 0], flat[:, 1:] = self.x_ref[row], off[row, 1:]
            width = CABLE_PX * drawing.conductor_width(g, int(g.row_conductor[row]))
            self.handles.append(
                scene.add_line_segments(
                    row_path(g, row),
                    polyline_segments(flat),
                    tuple(self.rgb[row].tolist()),
                    thickness=width,
                    thickness_units="screen",
                )  # fmt: skip
            )
        self.names = []  # (label, its position at true size)
        for place in g.conductors:
            at = np.array([g.tower_top[0, 0] - 6.0, place.attach_y_m, place.attach_z_m])
            label = scene.add_label(f"/line/{place.name}/name", place.name, position=tuple(at), anchor="center-right")
            self.names.append((label, at))
        self.clearance = Clearance(scene, g) if len(g.conductors) > 1 else None
        self.spacers = None
        if info is not None and getattr(info, "spacers", ()):
            zero = np.zeros((len(info.spacers), 2, 3))
            self.spacers = scene.add_line_segments("/line/spacers", zero, drawing.SPACER_RGB, thickness=3.0,
                                                   thickness_units="screen")  # fmt: skip

    def drawn(self, cable: np.ndarray, along: float, across: float, vertical: float = 1.0) -> np.ndarray:
        """A frame's cable (R, P, 3) as drawn: along-line motion about the chords, across about each row's y0,
        heights x `vertical` (about z = 0, the attachment level, as the whole scene)."""
        out = exaggerate_y_about(drawing.exaggerate_cable(cable, self.x_ref, along), across, self.y0)
        return drawing.exaggerate_scene(out, vertical, 1.0)

    def set_vertical(self, vertical: float) -> None:
        """The names' places for heights drawn x `vertical`."""
        for label, at in self.names:
            label.position = tuple(drawing.exaggerate_scene(at, vertical, 1.0))

    def draw(self, f: Frame, along: float, across: float, vertical: float = 1.0) -> None:
        cable = self.drawn(f.cable_xyz, along, across, vertical)
        recolor = f.slack != self._slack_drawn
        slack = np.array(drawing.SLACK_RGB, dtype=np.uint8)
        for row, handle in enumerate(self.handles):
            handle.points = polyline_segments(cable[row])
            if recolor:  # one RGB for the whole polyline (viser takes (3,) or (N, 2, 3))
                handle.colors = slack if f.slack else self.rgb[row]
        self._slack_drawn = f.slack
        if self.spacers is not None:
            self.spacers.points = drawing.spacer_segments(self.info, cable)
        if self.clearance is not None:
            self.clearance.draw(f, self, along, across, vertical)

    def strings_initial(self) -> np.ndarray | None:
        """The strings at rest (C x K, 2, 3), pivot to clamp, conductor by conductor (None on a one-span line)."""
        g = self.g
        if g.n_spans < 2:
            return None
        towers = g.string_towers
        places = g.conductors or None
        if places is None:
            pivots = g.tower_top[towers]
            return np.stack([pivots, pivots - [0.0, 0.0, g.string_length_m]], axis=1)
        segs = []
        for c in places:
            for k in towers:
                end = [g.tower_top[k, 0], c.attach_y_m, c.attach_z_m]
                segs.append([[end[0], end[1], end[2] + c.string_length_m], end])
        return np.array(segs, dtype=float)

    def strings_drawn(self, f: Frame, along: float, across: float) -> np.ndarray:
        """The strings as drawn: the clamp's offsets along and across the line from its pivot exaggerated."""
        segs = drawing.exaggerate_strings(f, along)
        return exaggerate_y_about(segs, across, segs[:, :1, 1]) if segs.size else segs


class Clearance:
    """The segment joining the closest pair of conductors and its label."""

    def __init__(self, scene: viser.SceneApi, g: LineGeometry) -> None:
        self.g, self.pairs = g, pairs(g)
        self.names = [f"{g.conductors[i].name}-{g.conductors[j].name}" for i, j in self.pairs]
        zero = np.zeros((1, 2, 3))
        self.segment = scene.add_line_segments("/line/clearance", zero, drawing.CLEARANCE_RGB, thickness=CLEARANCE_PX,
                                               thickness_units="screen")  # fmt: skip
        self.label = scene.add_label("/line/clearance_label", "", anchor="bottom-left")
        self.text = ""  # the label's text at the frame drawn
        self.distance_m = float("nan")

    def draw(self, f: Frame, rows: Rows, along: float, across: float, vertical: float = 1.0) -> None:
        known = None if f.clearance_m is None else np.asarray(f.clearance_m)[None]
        best, dist, where, seg = drawing.closest_pair(f.cable_xyz[None], self.g, known)
        p = int(best[0])
        self.distance_m = float(dist[0])
        self.text = f"{self.names[p]} {self.distance_m:.2f} m"
        pts = seg[0].copy()  # (2, 3) on conductors i and j
        n = self.g.n_spans
        span, idx = where[0]
        for e, c in enumerate(self.pairs[p]):  # drawn as their conductors are: about the chord and y0 of that row
            row = c * n + int(span)
            x_ref = rows.x_ref[row, int(idx)]  # the chord's x at the first conductor's closest point
            pts[e, 0] = x_ref + along * (pts[e, 0] - x_ref)
            pts[e, 1] = rows.y0[row, 0] + across * (pts[e, 1] - rows.y0[row, 0])
        pts[:, 2] *= vertical
        self.segment.points = pts[None]
        self.label.text = self.text
        self.label.position = tuple(0.5 * (pts[0] + pts[1]))
