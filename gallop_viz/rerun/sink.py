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
                               worst point (trails.Trails; with wind or out-of-plane motion)
    galloping/span_01 ...      Scalars [m], the span's largest peak-to-peak amplitude so far
    twist/max_deg, twist/mid_deg  Scalars [deg], the conductor's twist ([torsion] runs, `gallop_viz.rerun.twist`)
    world/span_01/twist        LineStrips3D, a marker across the conductor at mid-span of span 1 turned by the twist
    world/exaggeration         Points3D labelled with the drawing's exaggeration (static)
    scenario                   TextDocument with the scenario's key numbers (static)

A line of several conductors (issue 20, part 7; `gallop_viz.rerun.layout`): each conductor under its own
entity, world/A/span_01/cable ..., world/A/strings, world/A/span_01/ellipse, galloping/A/span_01 (earth wires
thinner and dark grey), the tension of each conductor's sections as tension/<section_key> ("tension/A",
"tension/A_section_2"), the closest pair joined by world/clearance (labelled with its distance) and every
pair's distance as clearance/A_B; the scale transform then goes on world/A ... and world/clearance. Below
the 3-D view, the orbit view (`gallop_viz.rerun.orbit`): each span's cross-section at its worst point, every
conductor's last TRAIL_S seconds there and its empirical galloping ellipses (orbit/span_01/...).

Exaggeration (`exaggerate`, `gallop run --exaggerate auto|K`): the drawn line is scaled by K in
height and across the line - Viser's "Vertical x" and "Out-of-plane x" at K, `drawing.exaggerate_scene`
- by a static `Transform3D(scale=(1, K, K))` on world/ground, world/towers, world/cross_arms,
world/strings and every world/span_k (cable and trail): the logged points stay true, only the
drawing is scaled (the wind arrow is not). Tension, energy, swing and amplitude series are never
scaled. `auto` (`drawing.auto_exaggeration`): at the first frame, from the initial displacement
from rest (and with wind the REA design envelope, `drawing.expected_amplitude_m`); at the end of
the run again from the run's largest displacement from rest, which the static transform, label
and blueprint then replace (a saved .rrd opens with the whole run's factor). The blueprint's camera
(`drawing.span_camera`) frames one span looking across the line: at the first frame the span of
the largest initial displacement from rest (the middle span of a line at rest), at the end the
span with the run's largest displacement from rest.

Everything goes through Rerun's public API: style (colours, radii, names) once with `static=True`,
the data of a batch of frames (`solver.run.batch.FrameBatch`) with one `send_columns` per entity,
its columns from the archetypes' `columns()` helpers and `rr.TimeColumn` (line strips handed to them
as Arrow arrays of their own type, `_strips`). `every` keeps one frame in `every` (the trails see
them all); the last frame of a run is always logged. Frames given one by one (`write`) and batches
smaller than `batch` frames are gathered until there are `batch` frames (fewer on a long line,
BATCH_BYTES) or `max_latency_s` of wall time has passed since the last batch went out, so a live
viewer lags at most that much (and frames paced slower than that go out as they come):
each `send_columns` costs ~0.2 ms whatever its size, ~1 us a row for these entities at 1024 rows.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from contextlib import ExitStack

import numpy as np
import rerun as rr

from gallop_viz.analysis.trails import Trails
from gallop_viz.rerun.layout import CABLE_RADIUS, Layout
from gallop_viz.rerun.layout import strips as _strips
from gallop_viz.rerun.orbit import Orbit
from gallop_viz.rerun.twist import TwistLog
from gallop_viz.rerun.view import View, choose_view, make_blueprint
from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import Sink
from solver import Frame, RunInfo, RunStats
from solver.run.batch import FrameBatch
from solver.run.frames import section_key, section_label

#: At most this much cable geometry in a batch [bytes]: a long line's batches stay small.
BATCH_BYTES = 8 << 20
#: Frames in the first batches of a run (then as many as the run has had, up to `batch`).
FIRST_BATCH = 256
# Negative radii are UI points in Rerun: a line 600 m away stays visible at any zoom (cables: `layout`).
TOWER_RADIUS = -1.0
ARM_RADIUS = -1.5


def _rgb(c: tuple[int, int, int]) -> list[int]:
    return [*c, 255]


def span_path(k: int) -> str:
    """Entity path of span k's cable (k from 1)."""
    return f"world/span_{k:02d}/cable"


class RerunSink(Sink):
    """Logs a run into a `rr.RecordingStream` whose sinks (file, gRPC, memory) the caller has set.
    `close_on_end`: disconnect the stream at the end; otherwise the file sinks are finalised (as at
    the end of a `with rec:` block) and live sinks keep serving (the caller disconnects later)."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        every: int = 1,
        batch: int = 1024,
        max_latency_s: float = 0.1,
        close_on_end: bool = True,
        exaggerate: float | str = "auto",
    ) -> None:
        if every < 1:
            raise ValueError("every must be >= 1")
        if exaggerate != "auto" and not float(exaggerate) >= 1.0:
            raise ValueError("exaggerate must be 'auto' or a number >= 1")
        self.exaggerate = exaggerate
        self.view: View | None = None  # the drawing's factor and camera, chosen at the first frame
        self._said = False
        self.rec = rec
        self.every = every
        self.batch = batch
        self.max_latency_s = max_latency_s
        self.close_on_end = close_on_end
        self.logged = 0  # frames sent
        self._seen = 0  # frames given to the sink
        self._held: list | None = None  # arrays of the frames not yet logged, one per FrameBatch field
        self._n_held = 0
        self._flushed = 0.0  # when the last batch went out (a frame held after a long pause goes at once)
        self._tail: tuple[FrameBatch, Trails.Batch] | None = None  # the newest frame, when it was not kept
        self._scope = ExitStack()

    # -- static part ----------------------------------------------------------------------------
    def begin(self, info: RunInfo) -> None:
        self.info, self._flushed = info, time.monotonic()
        rec, g, style = self.rec, info.geometry, _styles()
        if not self.close_on_end:
            self._scope.enter_context(rec)  # its exit finalises the file sinks and leaves live ones serving
        rec.log("world", style["world"], static=True)
        verts, tris = drawing.ground_rect(g)
        ground = rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=_rgb(drawing.GROUND_RGB))
        rec.log("world/ground", ground, static=True)
        towers = rr.LineStrips3D(drawing.tower_segments(g), radii=TOWER_RADIUS, colors=_rgb(drawing.TOWER_RGB))
        rec.log("world/towers", towers, static=True)
        arms = rr.LineStrips3D(drawing.arm_segments(g), radii=ARM_RADIUS, colors=_rgb(drawing.ARM_RGB))
        rec.log("world/cross_arms", arms, static=True)
        self.layout = Layout.of(g)
        self.layout.log_static(rec)
        self.orbit = Orbit(info) if self.layout.several else None
        self.twist = TwistLog(f"{self.layout.rows[0]}/twist")  # from the first frame with the twist ([torsion])
        if getattr(info, "spacers", ()):
            look = rr.LineStrips3D.from_fields(radii=[-2.5], colors=[*drawing.SPACER_RGB, 255])
            rec.log("world/spacers", look, static=True)
            for sp, path in zip(info.spacers, self.layout.spacer_paths(info), strict=True):
                rec.log(path, rr.SeriesLines(names=f"{sp.label} [N]"), static=True)
        if self.orbit is not None:
            self.orbit.log_static(rec)
        if info.n_spans > 1:
            who = [f"{c.name} " for c in g.conductors] or [""]
            names = [f"{c}string {k}" for c in who for k in g.string_towers]  # numbered by tower
            rec.log("strings/swing_deg", rr.SeriesLines(names=names), static=True)
        for name in ("tension/horizontal", "tension/static", "tension/slack", "energy/total"):
            rec.log(name, style[name], static=True)
        self._section_paths = [f"tension/{rr.escape_entity_path_part(section_key(sec, k))}"
                               for k, sec in enumerate(info.sections)]  # fmt: skip
        for k, sec in enumerate(info.sections):  # several tension sections or conductors: one series each
            name = f"{section_label(sec, k)} (spans {sec.first_span + 1}-{sec.first_span + sec.n_spans}) [N]"
            colour = self.layout.section_rgba(sec.conductor)
            style = rr.SeriesLines(names=name, widths=1.5, colors=colour)
            rec.log(self._section_paths[k], style, static=True)
        self.trails = Trails(info)
        self._trails_on = False
        arrow = drawing.wind_arrow(info)
        if arrow is not None:
            origin, vector, label = arrow
            wind = rr.Arrows3D(
                origins=[origin], vectors=[vector], labels=[label], colors=_rgb(drawing.WIND_RGB), radii=1.2
            )
            rec.log("world/wind", wind, static=True)
            self._start_trails()
        self._peak_m = np.zeros(g.n_rows)  # each row's (span's) largest displacement from rest so far [m]

    # -- the drawing's exaggeration and camera ------------------------------------------------------
    def _track(self, xyz: np.ndarray, first: bool) -> None:
        """Each row's largest displacement from rest over the frames' cables (B, R, P, 3) so far."""
        d = drawing.displacement_from_rest_m(self.info, xyz)
        if first:  # the run's first frame: the view starts from its displacement from rest
            self._initial_m = d[0].copy()
        np.maximum(self._peak_m, d.max(axis=0), out=self._peak_m)

    def _start_view(self) -> None:
        """At the first logged frame: the drawing chosen from the initial displacement."""
        if self.view is None:
            self._show(choose_view(self.info, self._initial_m, self.exaggerate, start=True))

    def _end_view(self) -> None:
        """At the end: the drawing chosen from the run's largest displacement, logged again if it differs
        (without frames: the blueprint of the whole line)."""
        if self.view is None:
            self.rec.send_blueprint(make_blueprint(self.info, sections=self._sections(), twist=self.twist.on),
                                    make_active=True, make_default=True)  # fmt: skip
            return
        final = choose_view(self.info, self._peak_m, self.exaggerate, start=False)
        if (final.factor, final.span) != (self.view.factor, self.view.span) or self.orbit is not None:
            self._show(final)
        else:
            self.view = final  # the same drawing; its note names the run's whole motion

    def _show(self, view: View) -> None:
        """Log the drawing's scale, its label, the scenario's text and the blueprint of `view`
        (static: a later call replaces them)."""
        self.view, rec, info = view, self.rec, self.info
        scale = rr.Transform3D(scale=view.scale)
        for path in ["world/ground", "world/towers", "world/cross_arms", *self.layout.scaled]:
            rec.log(path, scale, static=True)
        eye, target = view.camera
        label = rr.Points3D([target + [0.0, 0.0, 0.3 * abs(eye[1] - target[1])]], labels=[view.label],
                            colors=[[235, 235, 235, 255]], radii=-1.0, show_labels=True)  # fmt: skip
        rec.log("world/exaggeration", label, static=True)
        rows = [*drawing.scenario_lines(info), ("drawing", view.label), ("camera", view.camera_note)]
        text = "\n".join(f"- **{k}**: {v}" for k, v in rows)
        text = f"### {info.scenario_name}\n\n{info.description}\n\n{text}\n"
        rec.log("scenario", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)
        blueprint = make_blueprint(info, view.camera, view.label, self._sections(), twist=self.twist.on)
        rec.send_blueprint(blueprint, make_active=True, make_default=True)

    def _sections(self) -> list:
        """The orbit views of a line of several conductors (none for one)."""
        return self.orbit.views(self.info) if self.orbit is not None else []

    def wait(self) -> None:
        """Say once how the Rerun view is drawn (after the run: the factor and span it ended with)."""
        if self.view is not None and not self._said:
            self._said = True
            print(f"rerun        {self.view.note()}", flush=True)

    def _start_trails(self) -> None:
        self._trails_on = True
        g = self.info.geometry
        for k in range(g.n_rows):
            self.rec.log(self.layout.trail(k), _styles()["trail"], static=True)
            name = f"{g.row_label(k)} [m p-p]"
            self.rec.log(self.layout.galloping[k], rr.SeriesLines(names=name), static=True)

    def _log_static_tension(self, t_s: float) -> None:
        static = [sec.static_tension_N for sec in self.info.sections] or [self.info.static_tension_N]
        t = rr.TimeColumn("sim_time", duration=np.array([t_s]))  # as the frames: truncated to ns
        self.rec.send_columns("tension/static", indexes=[t], columns=rr.Scalars.columns(scalars=[max(static)]))

    # -- the frames -----------------------------------------------------------------------------
    def write(self, frame: Frame) -> None:
        self._hold([getattr(frame, name) for name in _FIELDS], 1)

    def write_batch(self, batch: FrameBatch) -> None:
        if not self._n_held and len(batch) >= self._size(batch.cable_xyz[0].nbytes):
            self._take(batch, owned=False)  # big enough as it is
        else:
            self._hold([getattr(batch, name) for name in _FIELDS], len(batch))

    def _size(self, frame_bytes: int) -> int:
        """Frames in a batch: as many as the run has had so far, from FIRST_BATCH up to `batch` (so a
        short run's batches overlap the solver too), fewer on a line whose frames are large (BATCH_BYTES)."""
        size = min(self.batch, max(FIRST_BATCH, self._seen), BATCH_BYTES // max(frame_bytes, 1))
        return max(1, size)

    def _hold(self, values: list, n: int) -> None:
        """Copy n frames' fields (a frame's own arrays when n is 1, else a batch's) into the held
        frames' arrays; log them once there are a batch's worth, or `max_latency_s` after the last
        batch went out (so frames that come slowly, paced for a live view, go out as they come)."""
        one = np.ndim(values[0]) == 3  # a frame's cable (N, P, 3), not a batch's (n, N, P, 3)
        if self._n_held and self._n_held + n > len(self._held[0]):
            self.flush()  # no room left
        size = self._size(np.asarray(values[0] if one else values[0][0]).nbytes)
        if not self._n_held and n >= size:
            self._take(FrameBatch(*values), owned=False)
            return
        if not self._n_held:
            shapes = (None if v is None else np.shape(v)[0 if one else 1 :] for v in values)
            self._held = [None if sh is None else np.empty((size, *sh)) for sh in shapes]
        k = self._n_held
        for held, v in zip(self._held, values, strict=True):
            if held is not None:
                held[k : k + n] = v
        self._n_held = k + n
        if self._n_held >= len(self._held[0]) or time.monotonic() - self._flushed >= self.max_latency_s:
            self.flush()

    def flush(self) -> None:
        """Log the frames held so far as one batch."""
        self._flushed = time.monotonic()
        if self._n_held:
            n, self._n_held = self._n_held, 0
            self._take(FrameBatch(*(None if a is None else a[:n] for a in self._held)), owned=True)

    def _take(self, batch: FrameBatch, owned: bool) -> None:
        """Feed every frame of the batch to the trails and log the kept ones. `owned`: the batch's
        arrays are the sink's (else they are copied where they must outlive this call)."""
        n, seen = len(batch), self._seen
        self._seen = seen + n
        rows = np.flatnonzero(np.arange(seen, seen + n) % self.every == 0)
        xyz = batch.cable_xyz if owned else batch.cable_xyz.copy()  # the trails read it until their next update
        self._track(xyz, first=seen == 0)
        trails = self.trails.update_many(None, xyz=xyz.astype(float, copy=False))
        self._tail = None
        if not len(rows) or rows[-1] != n - 1:  # logged at the end if it is the run's last frame
            last = batch.slice(n - 1, n) if owned else FrameBatch.of_frames([batch.frame(n - 1)])
            self._tail = (last, trails)
        if len(rows):
            self._log(batch if len(rows) == n else _rows(batch, rows), rows, trails)

    def _log(self, b: FrameBatch, rows: np.ndarray, trails: Trails.Batch) -> None:
        """One `send_columns` per entity for the frames of `b`, which are the rows `rows` of the
        batch the trails last saw."""
        rec, n = self.rec, len(b)
        if b.twist_deg is not None and not self.twist.on:  # before the blueprint, which then shows its plot
            self.twist.log_static(rec)
        if self.logged == 0:  # the static tension's first point, at the first logged frame
            self._log_static_tension(float(b.t_s[0]))
            self._start_view()
        on = trails.moving[rows] | self._trails_on
        if on.any() and not self._trails_on:
            self._start_trails()
        t, slack = b.t_s, b.slack
        idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=b.step)]
        layout = self.layout
        for k in range(b.cable_xyz.shape[1]):
            cols = rr.LineStrips3D.columns(strips=_strips(b.cable_xyz[:, k]), colors=layout.row_colors(slack, k))
            rec.send_columns(layout.cable(k), indexes=idx, columns=cols)
        if b.string_pivot_xyz.shape[1]:
            n_str = b.string_pivot_xyz.shape[1] // len(layout.strings)  # each conductor's strings
            for c, path in enumerate(layout.strings):
                own = slice(c * n_str, (c + 1) * n_str)
                segs = np.stack([b.string_pivot_xyz[:, own], b.string_end_xyz[:, own]], axis=2)
                cols = rr.LineStrips3D.columns(strips=_strips(segs.reshape(n * n_str, 2, 3)))
                cols = cols.partition(np.full(n, n_str))
                rec.send_columns(path, indexes=idx, columns=cols)
            rec.send_columns("strings/swing_deg", indexes=idx, columns=rr.Scalars.columns(scalars=b.string_swing_deg))
        if layout.several:
            layout.log_clearance(rec, b, idx)
            if self.info.spacers:
                layout.log_spacers(rec, self.info, b, idx)
            self.orbit.log(rec, b.cable_xyz, idx)
        rec.send_columns("tension/horizontal", indexes=idx, columns=rr.Scalars.columns(scalars=b.tension_N))
        if self.info.sections:
            for path, series in zip(self._section_paths, b.section_tension_N.T, strict=True):
                rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=series))
        self.twist.log(rec, b, idx)
        t_idx = [idx[0]]
        rec.send_columns("energy/total", indexes=t_idx, columns=rr.Scalars.columns(scalars=b.energy_J))
        if slack.any():
            marks = [rr.TimeColumn("sim_time", duration=t[slack])]
            rec.send_columns("tension/slack", indexes=marks, columns=rr.Scalars.columns(scalars=np.zeros(slack.sum())))
        if on.any():
            have = rows[on]  # the logged frames that have a trail
            marks = [rr.TimeColumn("sim_time", duration=t[on])]
            strips, amplitude = trails.strips(have, np.float32), trails.amplitude(have).T  # amplitude (N, S)
            for k in range(len(strips)):
                cols = rr.LineStrips3D.columns(strips=_strips(strips[k]))
                rec.send_columns(layout.trail(k), indexes=marks, columns=cols)
                cols = rr.Scalars.columns(scalars=amplitude[k])
                rec.send_columns(layout.galloping[k], indexes=marks, columns=cols)
        self.logged += n
        self._last_t = float(t[-1])

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        try:
            self.flush()
            if self._tail is not None:  # the last frame is always logged
                last, trails = self._tail
                self._log(last, np.array([len(trails.moving) - 1]), trails)
                self._tail = None
            if self.logged:
                self._log_static_tension(self._last_t)
            self._end_view()
        finally:
            self._scope.close()  # the file sinks finalised (a live stream's caller disconnects it)
            if self.close_on_end:
                self.rec.disconnect()  # flushes everything into the sinks first


def _rows(b: FrameBatch, rows: np.ndarray) -> FrameBatch:
    """The frames `rows` of a batch (copies)."""
    return FrameBatch(*(None if a is None else a[rows] for a in (getattr(b, name) for name in _FIELDS)))


_FIELDS = [f.name for f in dataclasses.fields(FrameBatch)]


@functools.cache
def _styles() -> dict[str, rr.AsComponents]:
    """The static styles that do not depend on the run (built once, on first use)."""
    return {
        "world": rr.ViewCoordinates.RIGHT_HAND_Z_UP,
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
