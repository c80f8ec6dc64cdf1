"""The orbit view of a line of several conductors (issue 20, part 7): for each span, the cross-section (the y-z
plane, looking along the line) at its worst point - the point of the span where a conductor has moved most so
far (the largest vertical peak-to-peak) - with every conductor's trajectory there.

Entities (true metres, never exaggerated; x is 0, the section's plane):

    orbit                     view coordinates RIGHT_HAND_Z_UP (static)
    orbit/span_01/A ...       Points3D, conductor A's position in span 1's section at each frame; the view shows
                              the last TRAIL_S seconds of them (a visible time range), so each orbit is drawn
    orbit/span_01/rest        Points3D, the conductors' positions at rest in still air at that point, and
    orbit/span_01/names       their names and the point's place along the span ("A at 80 m"), upwind of them
                              (static; logged again when the worst point moves)
    orbit/span_01/ellipses/rea, .../toye, .../cigre
                              LineStrips3D, every conductor's empirical galloping ellipse of that method, hung
                              from its wire at rest under the mean wind where the method puts it (mid-span or a
                              quarter span: `analysis.ellipse_check`; static). The view shows the method of
                              the section's place (Toye nearer a quarter span, REA nearer mid-span); the
                              others are hidden in the blueprint (shown from the blueprint panel)

The section's point is chosen per frame from the frames seen so far, so it settles once the galloping has grown;
its place along the span is named in the rest label ("A at 80 m").
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from gallop_viz.analysis.ellipse_check import span_ellipses
from gallop_viz.analysis.trails import TRAIL_S
from gallop_viz.sinks import drawing
from solver import RunInfo

#: Radius of an orbit's points and of the rest markers [UI points].
POINT_RADIUS = -3.0
REST_RADIUS = -4.0
#: The names are written this far upwind (-y) of the conductors' rest positions [m], clear of their orbits.
NAME_OFFSET_M = 2.0
#: At most this many spans get an orbit view (the first ones: a long line's views would be too small).
MAX_SPANS = 6


class Orbit:
    """Tracks each span's worst point and logs each conductor's position in that span's section."""

    def __init__(self, info: RunInfo) -> None:
        g = self.g = info.geometry
        self.ellipses = [span_ellipses(info, k) for k in range(min(g.n_spans, MAX_SPANS))]
        self.n_spans = min(g.n_spans, MAX_SPANS)
        n_points = info.cells_per_span + 1
        self.y0, self.z0 = drawing.rest_shape_m(info, n_points)  # (R, 1), (R, P)
        self.s = np.linspace(0.0, 1.0, n_points)
        self.sections = drawing.WorstSections(g, n_points)
        self._logged_point = np.full(g.n_spans, -1)

    @property
    def point(self) -> np.ndarray:
        """(N,) each span's section (a point index), mid-span until it moves."""
        return self.sections.point

    def path(self, k: int) -> str:
        return f"orbit/span_{k + 1:02d}"

    def log_static(self, rec: rr.RecordingStream) -> None:
        rec.log("orbit", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for k in range(self.n_spans):
            for c, place in enumerate(self.g.conductors):
                style = rr.Points3D.from_fields(radii=[POINT_RADIUS], colors=[[*drawing.conductor_rgb(self.g, c), 255]])
                rec.log(f"{self.path(k)}/{rr.escape_entity_path_part(place.name)}", style, static=True)
            for method, outlines in self.ellipses[k].items():
                strips = [np.concatenate([np.zeros((len(o), 1)), o], axis=1) for o in outlines]
                colour = [*drawing.ELLIPSE_RGB[method], 255]
                rec.log(f"{self.path(k)}/ellipses/{method}", rr.LineStrips3D(strips, colors=colour, radii=-1.0),
                        static=True)  # fmt: skip
        self._log_rest(rec)

    def _log_rest(self, rec: rr.RecordingStream) -> None:
        """Each span's rest markers at its section's point (static: a later call replaces them)."""
        g, lengths = self.g, self.g.row_lengths_m
        for k in range(self.n_spans):
            p = int(self.point[k])
            if p == self._logged_point[k]:
                continue
            self._logged_point[k] = p
            rows = np.flatnonzero(g.row_span == k)
            at = np.stack([np.zeros(len(rows)), self.y0[rows, 0], self.z0[rows, p]], axis=1)
            where = f"at {self.s[p] * lengths[rows[0]]:.0f} m"
            labels = [f"{c.name} {where}" for c in g.conductors]
            colors = [[*drawing.conductor_rgb(g, c), 255] for c in range(len(g.conductors))]
            rec.log(f"{self.path(k)}/rest", rr.Points3D(at, colors=[[200, 200, 200, 255]], radii=REST_RADIUS),
                    static=True)  # fmt: skip
            names = rr.Points3D(at - [0.0, NAME_OFFSET_M, 0.0], labels=labels, colors=colors, radii=0.0,
                                show_labels=True)  # fmt: skip
            rec.log(f"{self.path(k)}/names", names, static=True)

    def log(self, rec: rr.RecordingStream, xyz: np.ndarray, idx: list) -> None:
        """The conductors' positions in each span's section for frames' cables (B, R, P, 3) logged at `idx`."""
        g, b = self.g, len(xyz)
        worst = self.sections.update(xyz)  # (B, N) each span's worst point after each frame
        for k in range(self.n_spans):
            rows, p = np.flatnonzero(g.row_span == k), worst[:, k]
            for c, row in enumerate(rows):
                yz = xyz[np.arange(b), row, p, 1:]
                pos = np.concatenate([np.zeros((b, 1)), yz], axis=1)
                path = f"{self.path(k)}/{rr.escape_entity_path_part(g.conductors[c].name)}"
                rec.send_columns(path, indexes=idx, columns=rr.Points3D.columns(positions=pos))
        self._log_rest(rec)

    def views(self, info: RunInfo) -> list[rrb.Spatial3DView]:
        """One view per span: its section seen along the line from +x (downwind +y to the right, z up), framing
        every conductor's rest position with half the REA envelope around it (after frames: the conductors' motion
        there so far, and their names); the last TRAIL_S seconds shown."""
        g = self.g
        amplitude, _ = drawing.expected_amplitude_m(info, 0.0)
        window = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
                                      end=rrb.TimeRangeBoundary.cursor_relative())  # fmt: skip
        out = []
        for k in range(self.n_spans):
            rows = np.flatnonzero(g.row_span == k)
            p = int(self.point[k])
            y, z = self.y0[rows, 0], self.z0[rows, p]
            lo, hi = self.sections.zmin, self.sections.zmax
            if lo is None:
                y, z, margin = y, z, max(amplitude, 1.0)
            else:  # the names upwind, each conductor's vertical motion, 1 m around
                y, z, margin = np.concatenate([y - NAME_OFFSET_M - 1.0, y]), np.concatenate(
                    [lo[rows, p], hi[rows, p]]), 1.0  # fmt: skip
            s = self.s[p]
            shown = "toye" if min(abs(s - 0.25), abs(s - 0.75)) < abs(s - 0.5) else "rea"
            shown = shown if shown in self.ellipses[k] else None
            shapes = list(self.ellipses[k].get(shown, []))
            if shapes:  # the ellipses in view too
                y, z = np.concatenate([y, *(o[:, 0] for o in shapes)]), np.concatenate([z, *(o[:, 1] for o in shapes)])
                margin = 1.0
            centre = np.array([0.0, 0.5 * (y.min() + y.max()), 0.5 * (z.min() + z.max())])
            half = 0.5 * max(np.ptp(y), np.ptp(z)) + margin
            distance = drawing.FRAME_MARGIN * half / np.tan(np.radians(0.5 * drawing.VIEW_FOV_DEG))
            eye = rrb.EyeControls3D(position=centre + [distance, 0.0, 0.0], look_target=centre, eye_up=(0.0, 0.0, 1.0))
            label = {"rea": "REA", "toye": "Toye", "cigre": "CIGRE"}
            name = f"span {k + 1} section (y-z, m, true size)" + (f", {label[shown]} ellipses" if shown else "")
            hidden = {f"/{self.path(k)}/ellipses/{m}": rrb.EntityBehavior(visible=False) for m in self.ellipses[k]
                      if m != shown}  # fmt: skip
            grid = rrb.LineGrid3D(visible=True, spacing=1.0, plane=rr.components.Plane3D.YZ)  # a metre a square
            view = rrb.Spatial3DView(origin=f"/{self.path(k)}", name=name, eye_controls=eye, time_ranges=window,
                                     line_grid=grid, overrides=hidden)  # fmt: skip
            out.append(view)
        return out
