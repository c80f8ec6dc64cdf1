"""Rerun sink: the line in 3-D and its tension, energy and string swing as time series.

Entities (metres, z up, MODEL.md section 7; time on the `sim_time` timeline in seconds, and the
solver step on `step`):

    world                      view coordinates RIGHT_HAND_Z_UP (static)
    world/ground               Mesh3D, 30 m below the attachment level (static)
    world/towers               LineStrips3D, lattice-like towers (static)
    world/cross_arms           LineStrips3D (static)
    world/span_01/cable ...    LineStrips3D, one strip per span; red while the cable is slack
    world/strings              LineStrips3D, the N - 1 suspension strings (they swing)
    tension/horizontal         Scalars [N], the horizontal tension (uniform along the line)
    tension/static             Scalars [N], the static tension (two points: start and end; the largest
                               section's on a line of several tension sections)
    tension/section_k          Scalars [N], tension section k's horizontal tension (lines of several)
    tension/slack              Scalars at 0 N, drawn as markers at the instants the cable is slack
    energy/total               Scalars [J], the model's energy invariant (MODEL.md section 3)
    strings/swing_deg          Scalars [deg], one series per string
    world/wind                 Arrows3D at the line's start pointing +y, labelled with the speed
                               (static; only when the run has wind)
    world/span_01/ellipse ...  LineStrips3D, the last TRAIL_S seconds of the path of the span's
                               worst point (galloping.Trails; with wind or out-of-plane motion)
    galloping/span_01 ...      Scalars [m], the span's largest peak-to-peak amplitude so far
    scenario                   TextDocument with the scenario's key numbers (static)

Style (colours, radii, names) is logged once as static; per frame only the data goes out, in
batches through `send_columns` (a batch closes after `batch` frames or `max_latency_s` of wall
time, whichever comes first, so a live viewer lags at most that much; 256 frames rather than more
lets Rerun's own threads encode and write a batch while the solver computes the next). `every`
keeps one frame in `every`; the last frame is always logged. The galloping trails of a batch are
computed at once (`Trails.update_many`, compiled), from every frame, kept or not.
"""

from __future__ import annotations

import time

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.components import LineStrip3DBatch
from rerun.encodings import Vec3DBatch
from rerun_bindings import finalize_deferred_sinks

from solver import Frame, RunInfo, RunStats

from . import drawing
from .galloping import Trails, wind_arrow, wind_of
from .sinks import Sink

# Negative radii are UI points in Rerun: a line 600 m away stays visible at any zoom.
CABLE_RADIUS = -2.0
STRING_RADIUS = -2.5
TOWER_RADIUS = -1.0
ARM_RADIUS = -1.5


def _rgb(c: tuple[int, int, int]) -> list[int]:
    return [*c, 255]


def span_path(k: int) -> str:
    """Entity path of span k's cable (k from 1)."""
    return f"world/span_{k:02d}/cable"


def make_blueprint(info: RunInfo, camera: tuple | None = None) -> rrb.Blueprint:
    """3-D view of the line beside the tension plot; energy, string swing and the scenario's
    numbers below; the time panel pinned to `sim_time`. `camera`: (eye, target) [m], default a
    view of the whole line."""
    eye, target = camera if camera is not None else drawing.home_camera(info.geometry)
    below = [rrb.TimeSeriesView(origin="/energy", name="energy [J]")]
    if info.n_spans > 1:
        below.append(rrb.TimeSeriesView(origin="/strings", name="string swing [deg]"))
    if wind_of(info)["wind_speed_m_s"] > 0:
        below.insert(0, rrb.TimeSeriesView(origin="/galloping", name="galloping amplitude [m p-p]"))
    below.append(rrb.TextDocumentView(origin="/scenario", name="scenario"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="/world",
                name="line (m, z up)",
                eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=(0.0, 0.0, 1.0)),
                line_grid=rrb.LineGrid3D(visible=False),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/tension", name="horizontal tension [N]"),
                rrb.Tabs(*below),
                row_shares=[3, 2],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time", state="expanded"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


class RerunSink(Sink):
    """Logs a run into a `rr.RecordingStream` whose sinks (file, gRPC server, viewer, memory) the
    caller has set. `close_on_end`: disconnect the stream at the end; otherwise only file sinks
    are finalised and live sinks keep serving (the caller disconnects later)."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        every: int = 1,
        batch: int = 256,
        max_latency_s: float = 0.1,
        close_on_end: bool = True,
    ) -> None:
        if every < 1:
            raise ValueError("every must be >= 1")
        self.rec = rec
        self.every = every
        self.batch = batch
        self.max_latency_s = max_latency_s
        self.close_on_end = close_on_end
        self.logged = 0  # frames sent
        self._pending: list[Frame] = []  # frames not yet given to the trails, up to the newest kept one
        self._kept: list[int] = []  # indices into _pending of the frames to log
        self._buf_since = 0.0
        self._seen = 0

    # -- static part ----------------------------------------------------------------------------
    def begin(self, info: RunInfo) -> None:
        self.info = info
        rec, g = self.rec, info.geometry
        rec.send_blueprint(make_blueprint(info), make_active=True, make_default=True)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        verts, tris = drawing.ground_rect(g)
        rec.log(
            "world/ground",
            rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=_rgb(drawing.GROUND_RGB)),
            static=True,
        )
        towers = drawing.tower_segments(g)
        rec.log(
            "world/towers", rr.LineStrips3D(towers, radii=TOWER_RADIUS, colors=_rgb(drawing.TOWER_RGB)), static=True
        )
        rec.log(
            "world/cross_arms",
            rr.LineStrips3D(drawing.arm_segments(g), radii=ARM_RADIUS, colors=_rgb(drawing.ARM_RGB)),
            static=True,
        )
        for k in range(1, info.n_spans + 1):
            rec.log(span_path(k), rr.LineStrips3D.from_fields(radii=[CABLE_RADIUS]), static=True)
        if info.n_spans > 1:
            rec.log(
                "world/strings",
                rr.LineStrips3D.from_fields(radii=[STRING_RADIUS], colors=_rgb(drawing.STRING_RGB)),
                static=True,
            )
            names = [f"string {k}" for k in info.geometry.string_towers]  # numbered by tower
            rec.log("strings/swing_deg", rr.SeriesLines(names=names), static=True)
        rec.log(
            "tension/horizontal",
            rr.SeriesLines(colors=_rgb(drawing.CABLE_RGB), names="horizontal tension [N]", widths=2.0),
            static=True,
        )
        rec.log("tension/static", rr.SeriesLines(colors=[150, 150, 150, 255], names="static tension [N]"), static=True)
        for k, sec in enumerate(info.sections):  # a line of several tension sections: one series each
            name = f"section {k + 1} (spans {sec.first_span + 1}-{sec.first_span + sec.n_spans}) [N]"
            rec.log(f"tension/section_{k + 1}", rr.SeriesLines(names=name, widths=1.5), static=True)
        rec.log(
            "tension/slack",
            rr.SeriesPoints(colors=_rgb(drawing.SLACK_RGB), names="slack (T = 0)", markers="cross", marker_sizes=4.0),
            static=True,
        )
        rec.log("energy/total", rr.SeriesLines(colors=[120, 60, 160, 255], names="energy [J]"), static=True)
        self.trails = Trails(info)
        self._trails_on = False
        arrow = wind_arrow(info)
        if arrow is not None:
            origin, vector, label = arrow
            rec.log(
                "world/wind",
                rr.Arrows3D(
                    origins=[origin], vectors=[vector], labels=[label], colors=_rgb(drawing.WIND_RGB), radii=1.2
                ),
                static=True,
            )
            self._start_trails()
        text = "\n".join(f"- **{k}**: {v}" for k, v in drawing.scenario_lines(info))
        text = f"### {info.scenario_name}\n\n{info.description}\n\n{text}\n"
        rec.log("scenario", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)

    def _start_trails(self) -> None:
        self._trails_on = True
        for k in range(1, self.info.n_spans + 1):
            self.rec.log(
                f"world/span_{k:02d}/ellipse",
                rr.LineStrips3D.from_fields(radii=[CABLE_RADIUS], colors=_rgb(drawing.TRAIL_RGB)),
                static=True,
            )
            self.rec.log(f"galloping/span_{k:02d}", rr.SeriesLines(names=f"span {k} [m p-p]"), static=True)

    # -- per frame ------------------------------------------------------------------------------
    def write(self, frame: Frame) -> None:
        keep = self._seen % self.every == 0
        self._seen += 1
        self._pending.append(frame)  # every frame feeds the trails; the kept ones are also logged
        if not keep:
            return
        self._kept.append(len(self._pending) - 1)
        if len(self._kept) == 1:
            self._buf_since = time.monotonic()
            if self.logged == 0:
                self._log_static_tension(frame.t_s)
        if len(self._kept) >= self.batch or time.monotonic() - self._buf_since >= self.max_latency_s:
            self.flush()

    def _log_static_tension(self, t_s: float) -> None:
        static = [sec.static_tension_N for sec in self.info.sections] or [self.info.static_tension_N]
        self.rec.send_columns(
            "tension/static",
            indexes=[rr.TimeColumn("sim_time", duration=[t_s])],
            columns=rr.Scalars.columns(scalars=[max(static)]),
        )

    def flush(self) -> None:
        """Send the buffered frames as one batch of columns (the trails see every frame up to the
        newest kept one; the frames skipped after it wait for the next batch)."""
        if not self._kept:
            return
        upto = self._kept[-1] + 1
        seen, self._pending = self._pending[:upto], self._pending[upto:]
        kept, self._kept = np.array(self._kept), []
        frames = [seen[j] for j in kept]
        shapes = np.stack([f.cable_xyz for f in seen]).astype(float, copy=False)  # (B', N, M + 1, 3)
        batch = self.trails.update_many(seen, xyz=shapes)
        on = batch.moving | self._trails_on
        if on.any() and not self._trails_on:
            self._start_trails()
        have = kept[on[kept]]  # the kept frames logged with a trail
        rec, n = self.rec, len(frames)
        t = np.array([f.t_s for f in frames], dtype=float)
        steps = np.array([f.step for f in frames], dtype=np.int64)
        idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=steps)]
        cables = shapes if len(kept) == len(seen) else shapes[kept]  # (B, N, M + 1, 3)
        slack = np.array([bool(f.slack) for f in frames])
        colors = np.where(slack, _packed(drawing.SLACK_RGB), _packed(drawing.CABLE_RGB)).astype(np.uint32)
        ones = np.ones(n, dtype=np.int64)
        for k in range(cables.shape[1]):
            cols = rr.LineStrips3D.columns(strips=_strips(cables[:, k]), colors=colors)
            rec.send_columns(span_path(k + 1), indexes=idx, columns=cols.partition(ones))
        n_str = frames[0].string_pivot_xyz.shape[0]
        if n_str:
            pivots = np.stack([f.string_pivot_xyz for f in frames])
            segs = np.stack([pivots, np.stack([f.string_end_xyz for f in frames])], axis=2)  # (B, N - 1, 2, 3)
            cols = rr.LineStrips3D.columns(strips=_strips(segs.reshape(n * n_str, 2, 3)))
            rec.send_columns("world/strings", indexes=idx, columns=cols.partition(np.full(n, n_str)))
            swing = np.stack([f.string_swing_deg for f in frames]).astype(float).ravel()
            cols = rr.Scalars.columns(scalars=swing)
            rec.send_columns("strings/swing_deg", indexes=idx, columns=cols.partition(np.full(n, n_str)))
        tension = np.array([f.tension_N for f in frames], dtype=float)
        rec.send_columns("tension/horizontal", indexes=idx, columns=rr.Scalars.columns(scalars=tension))
        if self.info.sections:
            per = np.array([f.section_tension_N for f in frames], dtype=float)  # (B, sections)
            for k in range(per.shape[1]):
                cols = rr.Scalars.columns(scalars=per[:, k])
                rec.send_columns(f"tension/section_{k + 1}", indexes=idx, columns=cols)
        energy = np.array([f.energy_J for f in frames], dtype=float)
        rec.send_columns("energy/total", indexes=[idx[0]], columns=rr.Scalars.columns(scalars=energy))
        if slack.any():
            rec.send_columns(
                "tension/slack",
                indexes=[rr.TimeColumn("sim_time", duration=t[slack])],
                columns=rr.Scalars.columns(scalars=np.zeros(int(slack.sum()))),
            )
        if len(have):
            tidx = [rr.TimeColumn("sim_time", duration=t[on[kept]])]
            ones = np.ones(len(have), dtype=np.int64)
            strips, amplitude = batch.strips(have), batch.amplitude(have)
            for k in range(cables.shape[1]):
                cols = rr.LineStrips3D.columns(strips=_strips(strips[k]))
                rec.send_columns(f"world/span_{k + 1:02d}/ellipse", indexes=tidx, columns=cols.partition(ones))
                amp = amplitude[:, k]
                rec.send_columns(f"galloping/span_{k + 1:02d}", indexes=tidx, columns=rr.Scalars.columns(scalars=amp))
        self.logged += n
        self._last_t = float(t[-1])

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self._pending and (not self._kept or self._kept[-1] != len(self._pending) - 1):
            self._kept.append(len(self._pending) - 1)  # the last frame is always logged
        self.flush()
        if self.logged:
            self._log_static_tension(self._last_t)
        self.rec.flush()
        if self.close_on_end:
            self.rec.disconnect()
        else:
            finalize_deferred_sinks(recording=self.rec.to_native())


def _strips(strips) -> pa.Array | np.ndarray:
    """Line strips for `LineStrips3D.columns` as the Arrow list array Rerun builds from them (from
    an (S, P, 3) array without its loop over the strips; from strips of different lengths without
    one conversion per strip)."""
    if isinstance(strips, np.ndarray):
        if not strips.size:
            return strips
        s, p = strips.shape[:2]
        offsets = np.arange(s + 1, dtype=np.int32) * np.int32(p)
        points = Vec3DBatch(strips.reshape(-1)).as_arrow_array()
        return pa.ListArray.from_arrays(offsets, points, type=LineStrip3DBatch._ARROW_DATATYPE)
    lengths = [len(a) for a in strips]
    if len(set(lengths)) <= 1:
        return _strips(np.stack(strips)) if strips else np.zeros((0, 0, 3))
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    points = Vec3DBatch(np.concatenate(strips).reshape(-1)).as_arrow_array()
    return pa.ListArray.from_arrays(offsets, points, type=LineStrip3DBatch._ARROW_DATATYPE)


def _packed(rgb: tuple[int, int, int]) -> int:
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF
