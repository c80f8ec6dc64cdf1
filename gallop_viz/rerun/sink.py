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

A batch's columns are built here straight in Arrow (the arrays, types and descriptors that
`Archetype.columns(...).partition(...)` and `rr.TimeColumn` give, tests/test_sink_batching.py),
each array converted once and copied into Arrow's own memory: an Arrow array that wraps numpy's
memory makes Rerun's threads take the GIL to free it after writing it, and the solver, which holds
the GIL, stalled on that for ~1 ms per batch.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.components import LineStrip3DBatch
from rerun.encodings import Vec3DBatch
from rerun_bindings import finalize_deferred_sinks

from gallop_viz.analysis.galloping import Trails, wind_arrow, wind_of
from gallop_viz.rerun.ipc import LOG_NUMBERS
from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import Sink
from solver import Frame, RunInfo, RunStats
from solver.run.frames import stacked_fields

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
        rec, g, style = self.rec, info.geometry, _styles()
        rec.send_blueprint(make_blueprint(info), make_active=True, make_default=True)
        rec.log("world", style["world"], static=True)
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
            rec.log(span_path(k), style["cable"], static=True)
        if info.n_spans > 1:
            rec.log("world/strings", style["strings"], static=True)
            names = [f"string {k}" for k in info.geometry.string_towers]  # numbered by tower
            rec.log("strings/swing_deg", rr.SeriesLines(names=names), static=True)
        rec.log("tension/horizontal", style["tension/horizontal"], static=True)
        rec.log("tension/static", style["tension/static"], static=True)
        for k, sec in enumerate(info.sections):  # a line of several tension sections: one series each
            name = f"section {k + 1} (spans {sec.first_span + 1}-{sec.first_span + sec.n_spans}) [N]"
            rec.log(f"tension/section_{k + 1}", rr.SeriesLines(names=name, widths=1.5), static=True)
        rec.log("tension/slack", style["tension/slack"], static=True)
        rec.log("energy/total", style["energy/total"], static=True)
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
            self.rec.log(f"world/span_{k:02d}/ellipse", _styles()["trail"], static=True)
            self.rec.log(f"galloping/span_{k:02d}", rr.SeriesLines(names=f"span {k} [m p-p]"), static=True)

    # -- per frame ------------------------------------------------------------------------------
    def write(self, frame: Frame) -> None:
        seen = self._seen
        self._seen = seen + 1
        self._pending.append(frame)  # every frame feeds the trails; the kept ones are also logged
        if seen % self.every:
            return
        kept = self._kept
        kept.append(len(self._pending) - 1)
        if len(kept) == 1:
            self._buf_since = time.monotonic()
        if len(kept) >= self.batch or time.monotonic() - self._buf_since >= self.max_latency_s:
            self.flush()

    def _log_static_tension(self, t_s: float) -> None:
        static = [sec.static_tension_N for sec in self.info.sections] or [self.info.static_tension_N]
        t = _Time("sim_time", _owned(np.array([round(1e9 * t_s)]), pa.duration("ns")))  # rr.TimeColumn's rounding
        cols = [_Column(_SCALARS, _scalars(np.array([max(static)], dtype=float)))]
        self.rec.send_columns("tension/static", indexes=[t], columns=cols)

    def flush(self) -> None:
        """Send the buffered frames as one batch of columns (the trails see every frame up to the
        newest kept one; the frames skipped after it wait for the next batch)."""
        if not self._kept:
            return
        upto = self._kept[-1] + 1
        seen, self._pending = self._pending[:upto], self._pending[upto:]
        kept, self._kept = self._kept, []
        every_one = len(kept) == len(seen)
        frames = seen if every_one else [seen[j] for j in kept]
        shapes, numbers = stacked_fields(seen, ("cable_xyz", "scalars"))  # (B', N, M + 1, 3): the block's rows
        shapes = shapes.astype(float, copy=False)
        # the frames' numbers: time, step, slack, tension, energy (log_batch's nums)
        nums = numbers[:, LOG_NUMBERS] if every_one else numbers[np.ix_(kept, LOG_NUMBERS)]
        strings = None
        if frames[0].string_pivot_xyz.shape[0]:
            strings = stacked_fields(frames, ("string_pivot_xyz", "string_end_xyz", "string_swing_deg"))
        per = np.array([f.section_tension_N for f in frames], dtype=float).T if self.info.sections else None
        self.log_batch(shapes, np.array(kept), nums, strings, per)

    def log_batch(
        self,
        shapes: np.ndarray,
        kept: np.ndarray,
        nums: np.ndarray,
        strings: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        sections: np.ndarray | None,
    ) -> None:
        """Log one batch from its arrays (what `flush` gathers from the frames, and the Rerun worker
        process of `rerun_proc` reads from the solver's memory): `shapes` (B', N, M + 1, 3) the cable of every
        frame since the last batch, the trails see them all; `kept` (B,) the indices of those logged;
        per logged frame `nums` (B, 5) time [s], step, slack, tension [N], energy [J], `strings` its
        strings' pivots and ends (B, K, 3) and swing (B, K) [deg] (None without strings) and
        `sections` (sections, B) each section's tension [N] (None on a line of one section).
        Each array goes to Arrow once, in Arrow's own memory (`_owned`), float32 points and float64
        scalars as Rerun stores them; the time columns are built once for all the entities."""
        if self.logged == 0:  # the static tension's first point, at the first logged frame
            self._log_static_tension(float(nums[0, 0]))
        every_one = len(kept) == len(shapes)
        batch = self.trails.update_many(None, xyz=shapes)  # keeps `shapes` until its next update
        on = batch.moving | self._trails_on
        if on.any() and not self._trails_on:
            self._start_trails()
        have = kept[on[kept]]  # the kept frames logged with a trail
        rec, n = self.rec, len(kept)
        t, tension, energy = nums[:, 0], nums[:, 3], nums[:, 4]
        steps, slack = nums[:, 1].astype(np.int64), nums[:, 2] != 0.0
        idx = [_duration("sim_time", t), _Time("step", _owned(steps, pa.int64()))]
        n_spans, n_pts = shapes.shape[1:3]
        cables, buf = _buffer((n_spans, n, n_pts, 3), np.float32)  # one conversion, each span contiguous
        cables[...] = (shapes if every_one else shapes[kept]).transpose(1, 0, 2, 3)
        size = n * n_pts * 3
        colors = _Column(_COLORS, _owned(np.where(slack, _SLACK, _CABLE).astype(np.uint32), pa.uint32()))
        for k in range(n_spans):
            points = pa.Array.from_buffers(pa.float32(), size, [None, buf], offset=k * size)
            strips = _Column(_STRIPS, _list(_offsets(n, n_pts), points))
            rec.send_columns(span_path(k + 1), indexes=idx, columns=[strips, colors])
        if strings is not None:
            pivots, ends, swing = strings
            n_str = pivots.shape[1]
            segs, buf = _buffer((n * n_str, 2, 3), np.float32)  # (B (N - 1), 2, 3)
            segs[:, 0] = pivots.reshape(-1, 3)
            segs[:, 1] = ends.reshape(-1, 3)
            points = pa.Array.from_buffers(pa.float32(), segs.size, [None, buf])
            strips = _Column(_STRIPS, _list(_offsets(n * n_str, 2), points), n_str)
            rec.send_columns("world/strings", indexes=idx, columns=[strips])
            swing = swing.reshape(-1).astype(float, copy=False)
            rec.send_columns("strings/swing_deg", indexes=idx, columns=[_Column(_SCALARS, _scalars(swing), n_str)])
        rec.send_columns("tension/horizontal", indexes=idx, columns=[_Column(_SCALARS, _scalars(tension))])
        if sections is not None:
            for k in range(len(sections)):
                cols = [_Column(_SCALARS, _scalars(sections[k]))]
                rec.send_columns(f"tension/section_{k + 1}", indexes=idx, columns=cols)
        rec.send_columns("energy/total", indexes=[idx[0]], columns=[_Column(_SCALARS, _scalars(energy))])
        if slack.any():
            rec.send_columns(
                "tension/slack",
                indexes=[_duration("sim_time", t[slack])],
                columns=[_Column(_SCALARS, _scalars(np.zeros(int(slack.sum()))))],
            )
        if len(have):
            tidx = [_duration("sim_time", t[on[kept]])]
            strips, amplitude = batch.strips(have, np.float32), batch.amplitude(have).T  # amplitude (N, S)
            for k in range(n_spans):
                cols = [_Column(_STRIPS, _strips(strips[k]))]
                rec.send_columns(f"world/span_{k + 1:02d}/ellipse", indexes=tidx, columns=cols)
                cols = [_Column(_SCALARS, _scalars(amplitude[k]))]
                rec.send_columns(f"galloping/span_{k + 1:02d}", indexes=tidx, columns=cols)
        self.logged += n
        self._last_t = float(t[-1])

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self._pending and (not self._kept or self._kept[-1] != len(self._pending) - 1):
            self._kept.append(len(self._pending) - 1)  # the last frame is always logged
        self.flush()
        if self.logged:
            self._log_static_tension(self._last_t)
        if self.close_on_end:
            self.rec.disconnect()  # flushes everything into the sinks first
        else:
            self.rec.flush()
            finalize_deferred_sinks(recording=self.rec.to_native())


@functools.cache
def _styles() -> dict[str, rr.AsComponents]:
    """The static styles that do not depend on the run (built once, on first use)."""
    return {
        "world": rr.ViewCoordinates.RIGHT_HAND_Z_UP,
        "cable": rr.LineStrips3D.from_fields(radii=[CABLE_RADIUS]),
        "strings": rr.LineStrips3D.from_fields(radii=[STRING_RADIUS], colors=_rgb(drawing.STRING_RGB)),
        "trail": rr.LineStrips3D.from_fields(radii=[CABLE_RADIUS], colors=_rgb(drawing.TRAIL_RGB)),
        "tension/horizontal": rr.SeriesLines(
            colors=_rgb(drawing.CABLE_RGB), names="horizontal tension [N]", widths=2.0
        ),
        "tension/static": rr.SeriesLines(colors=[150, 150, 150, 255], names="static tension [N]"),
        "tension/slack": rr.SeriesPoints(
            colors=_rgb(drawing.SLACK_RGB), names="slack (T = 0)", markers="cross", marker_sizes=4.0
        ),
        "energy/total": rr.SeriesLines(colors=[120, 60, 160, 255], names="energy [J]"),
    }


def _owned(values: np.ndarray, type: pa.DataType) -> pa.Array:
    """A 1-D array of fixed-width values copied into Arrow's own memory. An Arrow array wrapping
    numpy's memory (what `pa.array(ndarray)` gives) makes Rerun's threads take the GIL to free it once
    written, and the solver's thread, which holds the GIL, then stalls; this memcpy is cheaper."""
    values = np.ascontiguousarray(values)
    buf = pa.allocate_buffer(values.nbytes)
    np.frombuffer(buf, dtype=values.dtype)[...] = values
    return pa.Array.from_buffers(type, len(values), [None, buf])


def _buffer(shape: tuple[int, ...], dtype) -> tuple[np.ndarray, pa.Buffer]:
    """An array to fill in Arrow's own memory (see `_owned`), and that memory."""
    dtype = np.dtype(dtype)
    buf = pa.allocate_buffer(int(np.prod(shape)) * dtype.itemsize)
    return np.frombuffer(buf, dtype=dtype).reshape(shape), buf


@functools.lru_cache(maxsize=64)
def _offsets(n: int, step: int = 1) -> pa.Array:
    """int32 list offsets 0, step, ..., n step (n lists of `step` items; immutable, so shared)."""
    return _owned(np.arange(n + 1, dtype=np.int32) * np.int32(step), pa.int32())


def _list(offsets: pa.Array, points: pa.Array) -> pa.Array:
    """Line strips (`LineStrip3DBatch`'s Arrow type) from their offsets and flat float32 coordinates."""
    return pa.ListArray.from_arrays(
        offsets, pa.FixedSizeListArray.from_arrays(points, type=_VEC3D), type=LineStrip3DBatch._ARROW_DATATYPE
    )


def _scalars(values: np.ndarray) -> pa.Array:
    return _owned(values.astype(np.float64, copy=False), pa.float64())


def _duration(timeline: str, t_s: np.ndarray) -> _Time:
    """`rr.TimeColumn(timeline, duration=t_s)` (the same nanoseconds), in Arrow's memory."""
    ns = (np.asarray(t_s, dtype=float) * 1e9).astype("timedelta64[ns]").view(np.int64)
    return _Time(timeline, _owned(ns, pa.duration("ns")))


class _Time:
    """A time column (the `TimeColumnLike` that `send_columns` takes) from an Arrow array."""

    __slots__ = ("array", "timeline")

    def __init__(self, timeline: str, array: pa.Array) -> None:
        self.timeline, self.array = timeline, array

    def timeline_name(self) -> str:
        return self.timeline

    def as_arrow_array(self) -> pa.Array:
        return self.array


class _Column:
    """What `Archetype.columns(...).partition([per] * rows)` gives to `send_columns` (its descriptor
    and Arrow list array): `values` (Arrow), `per` of them in each row."""

    __slots__ = ("array", "descriptor")

    def __init__(self, descriptor: rr.ComponentDescriptor, values: pa.Array, per: int = 1) -> None:
        self.descriptor = descriptor
        self.array = pa.ListArray.from_arrays(_offsets(len(values) // per, per), values)

    def component_descriptor(self) -> rr.ComponentDescriptor:
        return self.descriptor

    def as_arrow_array(self) -> pa.Array:
        return self.array


def _strips(strips) -> pa.Array | np.ndarray:
    """Line strips for `LineStrips3D.columns` as the Arrow list array Rerun builds from them (from
    an (S, P, 3) array without its loop over the strips; from strips of different lengths without
    one conversion per strip)."""
    if isinstance(strips, np.ndarray):
        if not strips.size:
            return strips
        s, p = strips.shape[:2]
        return _list(_offsets(s, p), _flat32(strips))
    lengths = [len(a) for a in strips]
    if len(set(lengths)) <= 1:
        return _strips(np.stack(strips)) if strips else np.zeros((0, 0, 3))
    offsets = _owned(np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32), pa.int32())
    return _list(offsets, _flat32(np.concatenate(strips)))


def _flat32(xyz: np.ndarray) -> pa.Array:
    """(..., 3) points' coordinates as float32 (as `Vec3DBatch` converts them), flat, in Arrow."""
    return _owned(np.asarray(xyz, dtype=np.float32).reshape(-1), pa.float32())


def _packed(rgb: tuple[int, int, int]) -> int:
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


# What does not depend on the run, built once: the descriptors of the columns sent per frame (those
# `LineStrips3D.columns` and `Scalars.columns` give), the Arrow type of a point and the packed colours.
_STRIPS, _COLORS = (c.component_descriptor() for c in rr.LineStrips3D.columns(strips=[np.zeros((2, 3))], colors=[0]))
(_SCALARS,) = (c.component_descriptor() for c in rr.Scalars.columns(scalars=[0.0]))
_VEC3D = Vec3DBatch._ARROW_DATATYPE
_SLACK, _CABLE = np.uint32(_packed(drawing.SLACK_RGB)), np.uint32(_packed(drawing.CABLE_RGB))
