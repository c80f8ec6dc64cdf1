"""What the Rerun view shows: the blueprint (`make_blueprint`) and the drawing's exaggeration and camera
(`View`, `choose_view`; the rule is in `gallop_viz.rerun.sink`'s docstring and `gallop_viz.sinks.drawing`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import rerun.blueprint as rrb

from gallop_viz.sinks import drawing
from solver import RunInfo


def make_blueprint(
    info: RunInfo, camera: tuple | None = None, drawn: str = "", sections=(), twist: bool = False
) -> rrb.Blueprint:
    """3-D view of the line beside the tension plot; energy, string swing and the scenario's
    numbers below; the time panel pinned to `sim_time`. `camera`: (eye, target) [m], default a
    view of the whole line; `drawn`: the drawing's exaggeration, named in the view's title; `sections`:
    views of the spans' cross-sections (`orbit.Orbit.views`), below the 3-D view; `twist`: the run has the
    conductor's twist (`gallop_viz.rerun.twist`), plotted first below."""
    eye, target = camera if camera is not None else drawing.home_camera(info.geometry)
    below = [rrb.TimeSeriesView(origin="/energy", name="energy [J]")]
    if info.n_spans > 1:
        below.append(rrb.TimeSeriesView(origin="/strings", name="string swing [deg]"))
    if drawing.wind_arrow(info) is not None:
        below.insert(0, rrb.TimeSeriesView(origin="/galloping", name="galloping amplitude [m p-p]"))
    if getattr(info, "spacers", ()):
        below.insert(0, rrb.TimeSeriesView(origin="/spacers", name="spacer forces [N]"))
    if twist:
        below.insert(0, rrb.TimeSeriesView(origin="/twist", name="twist [deg]"))
    below.append(rrb.TextDocumentView(origin="/scenario", name="scenario"))
    right = [rrb.TimeSeriesView(origin="/tension", name="horizontal tension [N]"), rrb.Tabs(*below)]
    if info.geometry is not None and info.geometry.conductors:  # several conductors: their clearance
        right.insert(1, rrb.TimeSeriesView(origin="/clearance", name="clearance between conductors [m]"))
    line = rrb.Spatial3DView(
        origin="/world",
        name="line (m, z up)" + (f" - {drawn}" if drawn else ""),
        eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=(0.0, 0.0, 1.0)),
        line_grid=rrb.LineGrid3D(visible=False),
    )
    if sections:
        line = rrb.Vertical(line, rrb.Horizontal(*sections), row_shares=[1, 1])
    return rrb.Blueprint(
        rrb.Horizontal(
            line,
            rrb.Vertical(*right, row_shares=[3, 2, 2][: len(right) - 1] + [2]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time", state="expanded"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


@dataclasses.dataclass(frozen=True)
class View:
    """The 3-D view's drawing: `factor` (heights and across the line), the `span` framed (from 0),
    the `camera` (eye, target) [m, drawn frame], and what they were chosen from."""

    factor: float
    span: int
    camera: tuple[np.ndarray, np.ndarray]
    amplitude_m: float
    source: str
    auto: bool
    where: str = ""  # the row framed, as a user names it ("span 2", "A span 2"; empty: "span <span + 1>")

    @property
    def scale(self) -> tuple[float, float, float]:
        return drawing.scene_scale(self.factor, self.factor)

    @property
    def label(self) -> str:
        if self.factor == 1.0:
            return "drawn true size"
        return f"drawn x{self.factor:g} in height and across the line (not true amplitudes)"

    @property
    def camera_note(self) -> str:
        return f"{self.where or f'span {self.span + 1}'} ({self.source})"

    def note(self) -> str:
        """The line the run prints about the Rerun drawing."""
        how = f"auto: {self.amplitude_m:.3g} m from rest" if self.auto else "--exaggerate"
        return f"{self.label} ({how}); camera on {self.camera_note}; tension and plots true"


def choose_view(info: RunInfo, displacement_m: np.ndarray, exaggerate: float | str, start: bool) -> View:
    """The drawing for each row's (span's) largest displacement from rest so far `displacement_m` (R,) [m]:
    at the `start` the initial one (with wind at least the REA envelope), at the end the run's. The span
    framed has the row of the largest (the middle one of a line at rest); `auto` as `drawing.auto_exaggeration`
    (on a line of several conductors with the depth of all of them in that span for the sag, and the drawn
    spread across the line kept within AUTO_SAG_FRACTION of the span as well)."""
    sags, g = drawing.span_sags_m(info), info.geometry
    d = np.asarray(displacement_m, dtype=float)
    moving = d.max() > drawing.AT_REST_FRACTION * sags.min()
    row = int(np.argmax(d)) if moving else (info.n_spans - 1) // 2
    k = int(g.row_span[row]) if g is not None else row
    depth = _depth_m(info, k) if g is not None and g.conductors else float(sags[k])
    if start:
        amplitude, source = drawing.expected_amplitude_m(info, float(d[row]))
        source = ("largest initial displacement from rest" if moving else "at rest: the middle span") + (
            ", wind: the REA envelope" if "REA" in source else "")  # fmt: skip
    else:
        amplitude, source = float(d[row]), "the run's largest displacement from rest"
    span = float(g.span_lengths_m[k]) if g.span_lengths_m is not None else info.span_m
    auto = exaggerate == "auto"
    factor = drawing.auto_exaggeration(span, depth, amplitude) if auto else float(exaggerate)
    elevation = drawing.ACROSS_ELEVATION_DEG
    if g is not None and g.conductors:
        ys, zs = [0.0] + [c.attach_y_m for c in g.conductors], [c.attach_z_m for c in g.conductors]
        across = max(ys) - min(ys) + 2.0 * amplitude
        if auto:
            factor = min(factor, drawing.nice_floor(drawing.AUTO_SAG_FRACTION * span / across))
        if max(ys) - min(ys) > max(zs) - min(zs):  # side by side: seen from above, not one behind the other
            elevation = drawing.ABOVE_ELEVATION_DEG
    camera = drawing.span_camera(g, k, depth, amplitude, drawing.scene_scale(factor, factor), elevation)
    return View(factor, k, camera, amplitude, source, auto, g.row_label(row) if g is not None else "")


def _depth_m(info: RunInfo, k: int) -> float:
    """How far below span k's lower tower top the lowest conductor hangs at rest [m] (a line of several)."""
    g = info.geometry
    _, z0 = drawing.rest_shape_m(info, info.cells_per_span + 1)
    top = min(g.tower_top[k, 2], g.tower_top[k + 1, 2])
    return float(top - z0[g.row_span == k].min())
