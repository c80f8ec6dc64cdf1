"""The sinks' fast paths write what the plain ones wrote: batched CSV rows equal row-by-row ones,
batched Rerun output equals frame-by-frame output, and the in-plane shortcut of the galloping trails
equals the full projection. (The MCAP sink's: tests/gallop_viz/recording/test_mcap_sink.py.)"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from rerun.components import LineStrip3DBatch

from gallop_viz.analysis.galloping import TINY_M
from gallop_viz.analysis.trails import Trails
from gallop_viz.rerun import sink as rerun_sink
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks.base import CsvSink, frame_row, frame_rows, run_to_sinks
from solver import Simulation, load_scenario
from tests.gallop_viz.analysis.test_galloping import base_info, synthetic_frames, wind_info  # noqa: F401 (fixture)
from tests.gallop_viz.rerun.test_rerun_sink import read_columns


def run(name: str, t_end_s: float, n_spans: int | None = None):
    sc = load_scenario(name)
    if n_spans is not None:
        line = sc.line.__class__(**{**sc.line.__dict__, "n_spans": n_spans})
        sc = sc.__class__(**{**sc.__dict__, "line": line, "initial": sc.initial[:n_spans]})
    sim = Simulation(sc.with_overrides(t_end_s=t_end_s))
    return sim, list(sim.frames())


@pytest.fixture(scope="module")
def plane_run():
    return run("thesis-asym", 1.0)  # 2-D, starts slack


@pytest.fixture(scope="module")
def wind_run():
    return run("gallop-thesis-10ms", 6.0)  # 3-D with wind


# -- CSV ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["plane_run", "wind_run"])
def test_csv_rows_in_batches_equal_row_by_row(which, request, tmp_path):
    sim, frames = request.getfixturevalue(which)
    assert frame_rows(frames[3:9], frames[0]) == [frame_row(f, frames[0]) for f in frames[3:9]]
    assert frame_rows(frames[:4]) == [frame_row(f, frames[0]) for f in frames[:4]] and frame_rows([]) == []
    path = tmp_path / "run.csv"
    for _ in run_to_sinks(sim.info(), iter(frames), [CsvSink(path, flush_every=7)], sim.stats):
        pass
    lines = path.read_text().splitlines()
    assert len(lines) == len(frames) + 1
    assert lines[-1] == ",".join(frame_row(frames[-1], frames[0]))


def test_csv_interrupted_run_keeps_the_rows_held_back(plane_run, tmp_path):
    sim, frames = plane_run
    path = tmp_path / "run.csv"
    sink = CsvSink(path, flush_every=50)
    gen = run_to_sinks(sim.info(), iter(frames), [sink], sim.stats)
    for _ in range(12):
        next(gen)
    gen.close()  # like Ctrl-C: `end` runs
    assert len(path.read_text().splitlines()) == 13


# -- Rerun --------------------------------------------------------------------------------------
def rerun_columns(info, frames, tmp_path, name, **kw):
    path = tmp_path / f"{name}.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id=name)
    rec.set_sinks(rr.FileSink(str(path)))
    for _ in run_to_sinks(info, iter(frames), [RerunSink(rec, **kw)]):
        pass
    return read_columns(path)


def without_start_time(cols):
    """The columns (rows in time order, however the batches cut them) without the wall-clock start."""
    return {entity: c for entity, c in cols.items() if entity != "/__properties"}


def test_rerun_one_big_batch_equals_small_ones(wind_run, tmp_path):
    sim, frames = wind_run
    small = rerun_columns(sim.info(), frames, tmp_path, "small", batch=1)
    big = rerun_columns(sim.info(), frames, tmp_path, "big", batch=10_000, max_latency_s=1e9)
    assert "/world/span_01/ellipse" in big and "/galloping/span_02" in big
    assert without_start_time(small) == without_start_time(big)
    every = rerun_columns(sim.info(), frames, tmp_path, "every", every=3)
    assert len(every["/tension/horizontal"]["Scalars:scalars"]) == len(frames[::3]) + ((len(frames) - 1) % 3 != 0)


class RowByRow(RerunSink):
    """The reference for the batched sink: every kept frame sent on its own through Rerun's own
    conversions (`rr.TimeColumn`, `Archetype.columns`), the trails updated frame by frame."""

    def write(self, frame):
        self.trails.update(frame)
        keep = self._seen % self.every == 0
        self._seen += 1
        self._last = frame
        if keep:
            self._send(frame)

    def end(self, stats, error=None):
        if self._seen and (self._seen - 1) % self.every:
            self._send(self._last)  # the last frame is always logged
        if self.logged:
            self._log_static_tension(self._last_t)
        self.rec.disconnect()

    def _send(self, f):
        rec, info = self.rec, self.info
        if self.logged == 0:
            static = [sec.static_tension_N for sec in info.sections] or [info.static_tension_N]
            rec.send_columns(
                "tension/static",
                indexes=[rr.TimeColumn("sim_time", duration=[f.t_s])],
                columns=rr.Scalars.columns(scalars=[max(static)]),
            )
        if self.trails.moving and not self._trails_on:
            self._start_trails()
        t = np.array([f.t_s])
        idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=[f.step])]
        colour = rerun_sink._packed(rerun_sink.drawing.SLACK_RGB if f.slack else rerun_sink.drawing.CABLE_RGB)
        for k, cable in enumerate(f.cable_xyz):
            rec.send_columns(
                rerun_sink.span_path(k + 1),
                indexes=idx,
                columns=rr.LineStrips3D.columns(strips=[cable], colors=[colour]),
            )
        n_str = len(f.string_pivot_xyz)
        if n_str:
            segs = rerun_sink.drawing.strings_segments(f)
            cols = rr.LineStrips3D.columns(strips=list(segs)).partition([n_str])
            rec.send_columns("world/strings", indexes=idx, columns=cols)
            cols = rr.Scalars.columns(scalars=f.string_swing_deg).partition([n_str])
            rec.send_columns("strings/swing_deg", indexes=idx, columns=cols)
        rec.send_columns("tension/horizontal", indexes=idx, columns=rr.Scalars.columns(scalars=[f.tension_N]))
        for k, x in enumerate(f.section_tension_N if info.sections else []):
            rec.send_columns(f"tension/section_{k + 1}", indexes=idx, columns=rr.Scalars.columns(scalars=[x]))
        rec.send_columns("energy/total", indexes=[idx[0]], columns=rr.Scalars.columns(scalars=[f.energy_J]))
        if f.slack:
            rec.send_columns("tension/slack", indexes=[idx[0]], columns=rr.Scalars.columns(scalars=[0.0]))
        if self._trails_on:
            for k, (points, amplitude) in enumerate(zip(self.trails.points(), self.trails.amplitude_m(), strict=True)):
                cols = rr.LineStrips3D.columns(strips=[points])
                rec.send_columns(f"world/span_{k + 1:02d}/ellipse", indexes=[idx[0]], columns=cols)
                cols = rr.Scalars.columns(scalars=[amplitude])
                rec.send_columns(f"galloping/span_{k + 1:02d}", indexes=[idx[0]], columns=cols)
        self.logged += 1
        self._last_t = f.t_s


def column_types(path):
    """entity path, column -> its Arrow type and field metadata (what a viewer reads a column as)."""
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        if str(chunk.entity_path) == "/__properties":
            continue
        for field in chunk.to_record_batch().schema:
            if field.name != "rerun.controls.RowId":
                out.setdefault((str(chunk.entity_path), field.name), set()).add(
                    (str(field.type), tuple(sorted((field.metadata or {}).items())))
                )
    return out


@pytest.mark.parametrize(
    ("name", "t_end_s", "kw"),
    [
        ("gallop-thesis-10ms", 12.0, {"batch": 16}),  # 3-D, the trails from the start, a tail batch
        ("gallop-thesis-10ms", 12.0, {"every": 3, "batch": 5}),
        ("thesis-asym", 1.0, {"batch": 9}),  # 2-D, slack
        ("line-sections", 1.0, {"every": 2, "batch": 4}),  # tension sections
    ],
)
def test_rerun_batches_write_what_rerun_s_own_conversions_write_frame_by_frame(name, t_end_s, kw, tmp_path):
    """Content (values, times, steps) and column types of the batched sink's recording are those
    of the frames sent one by one through `Archetype.columns` (Arrow arrays built by the sink itself)."""
    sim, frames = run(name, t_end_s)
    got_path, want_path = tmp_path / "batched.rrd", tmp_path / "rows.rrd"
    for cls, path in ((RerunSink, got_path), (RowByRow, want_path)):
        rec = rr.RecordingStream("gallop-test", recording_id="same")
        rec.set_sinks(rr.FileSink(str(path)))
        for _ in run_to_sinks(sim.info(), iter(frames), [cls(rec, **kw)]):
            pass
    got, want = without_start_time(read_columns(got_path)), without_start_time(read_columns(want_path))
    assert got == want
    assert len(got["/tension/horizontal"]["step"]) == len(frames[:: kw.get("every", 1)]) + (
        (len(frames) - 1) % kw.get("every", 1) != 0
    )
    assert column_types(got_path) == column_types(want_path)


def test_ragged_strips_are_the_arrow_array_rerun_builds():
    rng = np.random.default_rng(2)
    strips = [rng.normal(size=(k, 3)) for k in (1, 4, 2, 7)]
    got = rerun_sink._strips(strips)
    assert got.equals(LineStrip3DBatch(strips).as_arrow_array())
    same = rerun_sink._strips(strips[1:2] * 3)
    assert same.equals(LineStrip3DBatch(np.stack(strips[1:2] * 3)).as_arrow_array())
    block = rng.normal(size=(5, 6, 3))
    assert rerun_sink._strips(block).equals(LineStrip3DBatch(block).as_arrow_array())
    assert rerun_sink._strips(block[:0]).shape == (0, 6, 3)


# -- trails: the in-plane shortcut ----------------------------------------------------------------
class ReferenceTrails(Trails):
    """The projection of every frame (the code before the in-plane shortcut)."""

    def update(self, f):
        xyz = np.asarray(f.cable_xyz, dtype=float)
        p = np.einsum("dc,npc->dnp", self._dirs, xyz[..., 1:3])
        if self._pmin is None:
            self._pmin, self._pmax = p.copy(), p.copy()
            self._ring = np.zeros((self.capacity, *xyz.shape))
        else:
            np.minimum(self._pmin, p, out=self._pmin)
            np.maximum(self._pmax, p, out=self._pmax)
        self._ring[self._n % self.capacity] = xyz
        self._n += 1
        self.moving = self.moving or bool(np.any(np.abs(xyz[..., 1]) > TINY_M))


def test_trails_in_plane_shortcut_equals_the_full_projection(base_info):  # noqa: F811
    info = wind_info(base_info, wind_speed_m_s=10.0)
    frames = list(synthetic_frames(info, amp_z=1.0, amp_y=0.5, t_end=12.0))
    # in the plane (y = 0 exactly) for the first 40 frames, then out of it; one tiny y in between
    flat = [dataclasses.replace(f, cable_xyz=f.cable_xyz * [1.0, 0.0, 1.0]) for f in frames[:40]]
    tiny = flat[20].cable_xyz.copy()
    tiny[0, 3, 1] = TINY_M / 10
    run_ = flat[:20] + [dataclasses.replace(flat[20], cable_xyz=tiny)] + flat[21:] + frames[40:]
    for seq in (flat, run_):
        fast, ref = Trails(info, trail_s=3.0), ReferenceTrails(info, trail_s=3.0)
        for j, f in enumerate(seq):
            fast.update(f)
            ref.update(f)
            if j % 7 == 0 or j == len(seq) - 1:
                assert fast.moving == ref.moving
                assert np.array_equal(fast.worst(), ref.worst())
                assert np.array_equal(fast.amplitude_m(), ref.amplitude_m())
                assert all(np.array_equal(a, b) for a, b in zip(fast.points(), ref.points(), strict=True))
    assert not Trails(info).moving and fast.moving
