"""The Rerun sink's batches: whatever the cut (frames one by one, `write_batch` of any size, a
decimation across batch boundaries), the recording holds what the frames sent one at a time through
Rerun's own column helpers hold, with the same column types."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from gallop_viz.rerun import sink as rerun_sink
from gallop_viz.rerun.layout import packed
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks.base import run_batches_to_sinks, run_to_sinks
from solver import load_scenario, simulate
from solver.run.batch import FrameBatch
from tests.gallop_viz.rerun.test_rerun_sink import read_columns


def run(name: str, t_end_s: float):
    sim = simulate(load_scenario(name).with_overrides(t_end_s=t_end_s))
    return sim, list(sim.frames())


class RowByRow(RerunSink):
    """The reference: every kept frame sent on its own (`rr.TimeColumn`, `Archetype.columns`), the
    trails updated frame by frame."""

    def write(self, frame):
        self.trails.update(frame)
        self._track(frame.cable_xyz[None], first=self._seen == 0)
        keep = self._seen % self.every == 0
        self._seen += 1
        self._last = frame
        if keep:
            self._send(frame)

    def write_batch(self, batch):
        for frame in batch.frames():
            self.write(frame)

    def end(self, stats, error=None):
        if self._seen and (self._seen - 1) % self.every:
            self._send(self._last)  # the last frame is always logged
        if self.logged:
            self._log_static_tension(self._last_t)
        self._end_view()
        self.rec.disconnect()

    def _send(self, f):
        rec, info = self.rec, self.info
        if self.logged == 0:
            self._log_static_tension(f.t_s)
            self._start_view()
        if self.trails.moving and not self._trails_on:
            self._start_trails()
        idx = [rr.TimeColumn("sim_time", duration=np.array([f.t_s])), rr.TimeColumn("step", sequence=[f.step])]
        colour = packed(rerun_sink.drawing.SLACK_RGB if f.slack else rerun_sink.drawing.CABLE_RGB)
        for k, cable in enumerate(f.cable_xyz):
            cols = rr.LineStrips3D.columns(strips=[cable], colors=[colour])
            rec.send_columns(rerun_sink.span_path(k + 1), indexes=idx, columns=cols)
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


def record(path, info, frames, cls=RerunSink, cuts=None, **kw):
    """Log the frames into a file: one by one (`cuts` None) or as batches cut at `cuts`."""
    rec = rr.RecordingStream("gallop-test", recording_id="same")
    rec.set_sinks(rr.FileSink(str(path)))
    sink = cls(rec, **kw)
    if cuts is None:
        for _ in run_to_sinks(info, iter(frames), [sink]):
            pass
    else:
        batches = (FrameBatch.of_frames(frames[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True))
        for _ in run_batches_to_sinks(info, batches, [sink]):
            pass
    return path


def without_start_time(cols):
    """The columns (rows in time order, however the batches cut them) without the wall-clock start."""
    return {entity: c for entity, c in cols.items() if entity != "/__properties"}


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


def n_logged(n_frames: int, every: int) -> int:
    return len(range(0, n_frames, every)) + ((n_frames - 1) % every != 0)


@pytest.mark.parametrize(
    ("name", "t_end_s", "kw", "cuts"),
    [
        ("gallop-thesis-10ms", 12.0, {"batch": 16}, None),  # 3-D, the trails from the start, a tail batch
        ("gallop-thesis-10ms", 12.0, {"every": 3, "batch": 5}, None),
        ("gallop-thesis-10ms", 12.0, {"every": 4}, [0, 1, 5, 6, 50, 111, 121]),  # the last frame not kept
        ("thesis-asym", 1.0, {"batch": 9}, None),  # 2-D, slack
        ("thesis-asym", 1.0, {"batch": 5}, [0, 7, 8, 9, 14, 41]),  # straight through and gathered
        ("line-sections", 1.0, {"every": 2, "batch": 4}, None),  # tension sections
        ("line-sections", 1.0, {"every": 3}, [0, 10, 20, 41]),
    ],
)
def test_batches_write_what_rerun_s_helpers_write_frame_by_frame(name, t_end_s, kw, cuts, tmp_path):
    sim, frames = run(name, t_end_s)
    if cuts is not None:
        cuts = [c for c in cuts if c < len(frames)] + [len(frames)]
    got_path = record(tmp_path / "batched.rrd", sim.info(), frames, cuts=cuts, **kw)
    want_path = record(tmp_path / "rows.rrd", sim.info(), frames, cls=RowByRow, **kw)
    got, want = without_start_time(read_columns(got_path)), without_start_time(read_columns(want_path))
    assert got == want
    assert got["/tension/horizontal"]["step"][-1] == frames[-1].step
    assert len(got["/tension/horizontal"]["step"]) == n_logged(len(frames), kw.get("every", 1))
    assert column_types(got_path) == column_types(want_path)


def test_one_big_batch_equals_small_ones_and_frames_one_by_one(tmp_path):
    sim, frames = run("gallop-thesis-10ms", 6.0)
    info = sim.info()
    small = read_columns(record(tmp_path / "small.rrd", info, frames, batch=1))
    big = read_columns(record(tmp_path / "big.rrd", info, frames, cuts=[0, len(frames)]))
    assert "/world/span_01/ellipse" in big and "/galloping/span_02" in big
    assert without_start_time(small) == without_start_time(big)


@pytest.mark.parametrize("cut", [1, 100, 300, 700])
def test_a_long_run_in_batches_of_any_size_holds_every_frame(cut, tmp_path):
    """Batches grow from FIRST_BATCH frames as the run goes on: frames one by one, small batches and
    batches larger than the first ones all arrive, in order, once."""
    sim, frames = run("thesis-8m", 30.0)
    assert len(frames) > 4 * rerun_sink.FIRST_BATCH + 100  # batches of 256, 256, 512, then the rest
    cuts = [*range(0, len(frames), cut), len(frames)]
    cols = read_columns(record(tmp_path / "long.rrd", sim.info(), frames, cuts=cuts))
    assert cols["/tension/horizontal"]["step"] == [f.step for f in frames]
    assert [v[0] for v in cols["/energy/total"]["Scalars:scalars"]] == [f.energy_J for f in frames]


def test_batch_arrays_may_change_after_write_batch(tmp_path):
    """The solver may fill a batch's arrays again once `write_batch` returns: what was logged stays."""
    sim, frames = run("gallop-thesis-10ms", 6.0)
    info = sim.info()
    want = read_columns(record(tmp_path / "want.rrd", info, frames, every=4))
    rec = rr.RecordingStream("gallop-test", recording_id="same")
    rec.set_sinks(rr.FileSink(str(tmp_path / "reused.rrd")))
    sink = RerunSink(rec, every=4)
    sink.begin(info)
    whole = FrameBatch.of_frames(frames)
    for a in range(0, len(frames), 10):
        batch = whole.slice(a, min(a + 10, len(frames)))
        shared = FrameBatch.of_frames(list(batch.frames()))
        sink.write_batch(shared)
        for name in ("cable_xyz", "scalars", "string_pivot_xyz", "string_end_xyz", "string_swing_deg"):
            getattr(shared, name)[...] = np.nan  # the solver's next batch in the same memory
    sink.end(None)
    assert without_start_time(read_columns(tmp_path / "reused.rrd")) == without_start_time(want)


def test_frames_go_out_within_the_latency_and_paced_frames_at_once():
    """Held frames go out once `max_latency_s` has passed since the last batch: a frame that comes
    after a longer pause (a paced live view) goes out with those held, at once."""
    import time

    sim, frames = run("thesis-8m", 0.5)
    rec = rr.RecordingStream("gallop-test", recording_id="latency")
    rec.memory_recording()
    sink = RerunSink(rec, max_latency_s=0.3)
    sink.begin(sim.info())
    logged = []
    for f in frames[:6]:
        sink.write_batch(FrameBatch.of_frames([f]))
        logged.append(sink.logged)
        if len(logged) % 2 == 0:
            time.sleep(0.35)
    assert logged == [0, 0, 3, 3, 5, 5]  # the 2nd and 4th waited, the 3rd and 5th took them along
    sink.end(None)
    assert sink.logged == 6


def test_every_below_one_is_refused():
    with pytest.raises(ValueError, match="every must be >= 1"):
        RerunSink(rr.RecordingStream("gallop-test"), every=0)
