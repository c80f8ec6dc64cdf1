"""The MCAP sink: its scalars decode to the frames' values (odd values included), batches write the
messages of frame-by-frame writing, the geometry goes out at its display cadence and decodes to the
Foxglove SDK's own messages, a non-finite frame stops the run where it is, the file is flushed by
simulated time, and the chunk compression changes nothing a reader sees."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from foxglove.messages import SceneUpdate
from mcap.reader import make_reader

from gallop_viz.recording import format as fmt
from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording import sink as mcap_sink
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.scene import GeometryMessage, geometry_scene
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_batches_to_sinks, run_to_sinks
from solver import Simulation, load_scenario
from solver.errors import InputError, SimulationError
from solver.run.batch import FrameBatch


@pytest.fixture(scope="module")
def wind_run():
    sim = Simulation(load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=3.0))
    return sim, list(sim.frames())  # 3-D, with wind


@pytest.fixture(scope="module")
def plane_run():
    sim = Simulation(load_scenario("thesis-asym").with_overrides(t_end_s=1.0))
    return sim, list(sim.frames())  # 2-D, starts slack


def scalars_message(f, ground_z: float = -30.0) -> dict:
    """A frame's /gallop/scalars message as `mcap_scalars.to_dict` gives it back (the ground `ground_z` below the
    attachments: the default attachment height, 30 m)."""
    out = {"step": int(f.step), "slack": bool(f.slack)}
    out |= {k: float(getattr(f, k)) for k in mcap_scalars.DOUBLES + mcap_scalars.DOUBLES_LATE}
    out |= {k: np.asarray(getattr(f, k), dtype=float).tolist() for k in mcap_scalars.REPEATED}
    if f.section_tension_N is not None:
        out |= {k: np.asarray(getattr(f, k), dtype=float).tolist() for k in mcap_scalars.SECTIONS}
    if f.tower_load_N is not None:  # one repeated field a component
        out |= {k: np.asarray(f.tower_load_N, dtype=float)[:, j].tolist() for j, k in enumerate(mcap_scalars.TOWERS)}
    out[mcap_scalars.GROUND] = float(np.asarray(f.cable_xyz)[..., 2].min()) - ground_z
    return out


def same(a, b):
    """Dicts equal, NaN equal to NaN."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def write(path, sim, frames, batch=None, **kw):
    """Frames through an McapSink: one by one (`write`), or in batches of `batch` frames."""
    sink = McapSink(path, command=["t"], **kw)
    if batch is None:
        sink.begin(sim.info())
        try:
            for f in frames:
                sink.write(f)
        except SimulationError as exc:
            sink.end(sim.stats, exc)
            raise
        sink.end(sim.stats)
    else:
        batches = [FrameBatch.of_frames(frames[i : i + batch]) for i in range(0, len(frames), batch)]
        batches.insert(1, batches[0].slice(0, 0))  # an empty batch writes nothing
        for _ in run_batches_to_sinks(sim.info(), batches, [sink], sim.stats):
            pass
    return sink


def messages(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        channels = sorted(
            (c.topic, c.message_encoding, summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].data)
            for c in summary.channels.values()
        )
        msgs = [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    for m in meta.values():
        m.pop("created_utc", None)
    return channels, msgs, meta


def test_scalars_decode_to_the_frames_values_odd_ones_too(wind_run, tmp_path):
    sim, frames = wind_run
    f = frames[-1]
    odd = [
        dataclasses.replace(f, slack=True, tension_N=0.0, tension_star=-0.0, t_s=f.t_s + 1e-7, energy_J=1e300),
        dataclasses.replace(f, step=np.int64(2**40), t_s=np.float64(f.t_s + 1), y_drift_star=np.float32(0.1)),
        dataclasses.replace(f, t_s=f.t_s + 2, energy_star=math.nan, t_star=math.inf, y_drift_star=-math.inf),
        dataclasses.replace(f, t_s=f.t_s + 3, work_in_J=-5e-324, support_pull_N=np.array([-1e-300, 2.0])),
        dataclasses.replace(f, t_s=f.t_s + 4, string_swing_deg=np.array([math.nan]), damping_loss_J=1e-310),
    ]
    path = tmp_path / "odd.mcap"
    write(path, sim, [*frames, *odd])
    got = open_recording(path).scalars
    want = [scalars_message(g) for g in [*frames, *odd]]
    assert len(got) == len(want) and all(same(g, w) for g, w in zip(got, want, strict=True))


def test_section_tensions_are_written_on_a_line_of_sections(wind_run, tmp_path):
    sim, frames = wind_run
    two = {"section_tension_star": np.array([0.3, 0.4])}
    secs = [dataclasses.replace(g, section_tension_N=np.array([1.5, g.tension_N]), **two) for g in frames[:20]]
    for batch in (None, 8):
        path = tmp_path / f"sec{batch}.mcap"
        write(path, sim, secs, batch=batch)
        got = open_recording(path).scalars
        assert all(same(g, scalars_message(w)) for g, w in zip(got, secs, strict=True)) and len(got) == 20


def test_scalars_schema_names_and_versions():
    assert fmt.SCALARS_SCHEMA_NAME == f"gallop.v{fmt.FORMAT_VERSION}.Scalars"
    assert mcap_scalars.scalars_class("gallop.v7.Scalars").DESCRIPTOR.full_name == "gallop.v7.Scalars"
    versions = [fmt.scalars_schema_version(n) for n in ("gallop.Scalars.v1", "gallop.v2.Scalars", "gallop.v12.Scalars")]
    assert versions == [1, 2, 12]
    for bad in ("gallop.Scalars.v2", "gallop.v1.Scalars", "gallop.vx.Scalars", "other.v2.Scalars", "gallop.v2.Other"):
        assert fmt.scalars_schema_version(bad) is None


@pytest.mark.parametrize("which", ["plane_run", "wind_run"])
@pytest.mark.parametrize("cadence", [{}, {"geometry_every": 3}, {"geometry_hz": 0.0}, {"geometry_hz": 7.0}])
def test_batches_write_the_messages_of_frame_by_frame_writing(which, cadence, request, tmp_path):
    sim, frames = request.getfixturevalue(which)
    out = {}
    for batch in (None, 1, 7, 64, "run_to_sinks"):
        path = tmp_path / f"b{batch}.mcap"
        if batch == "run_to_sinks":  # the frames of a stream, each a batch of one
            sink = McapSink(path, command=["t"], flush_every_s=0.2, **cadence)
            for _ in run_to_sinks(sim.info(), iter(frames), [sink], sim.stats):
                pass
        else:
            sink = write(path, sim, frames, batch=batch, flush_every_s=0.2, **cadence)
        assert sink.frames == len(frames)
        out[batch] = messages(path)
    assert out[None] == out[1] == out[7] == out[64] == out["run_to_sinks"]
    _, msgs, meta = out[None]
    t = [f.t_s for f in frames]
    geo = [fmt.t_ns(f.t_s) for f in frames]
    every, hz = cadence.get("geometry_every"), cadence.get("geometry_hz", mcap_sink.GEOMETRY_HZ)
    if every is not None:
        want = geo[::every]
    else:
        want, last = [], -math.inf
        for ti, ns in zip(t, geo, strict=True):
            if not hz or ti - last >= 1 / hz * (1 - 1e-9):
                want.append(ns)
                last = ti
    want += [] if want[-1] == geo[-1] else [geo[-1]]  # the last frame always has its geometry
    assert [m[1] for m in msgs if m[0] == fmt.TOPIC_GEOMETRY] == want
    assert meta[fmt.META_END]["geometry_frames"] == str(len(want))
    if every is None and hz:
        seconds = np.diff([ns * 1e-9 for ns in want[:-1]])
        assert (seconds >= 1 / hz * (1 - 1e-9)).all()  # at most hz a second


@pytest.mark.parametrize("which", ["plane_run", "wind_run"])
def test_geometry_messages_decode_to_the_sdks_scene(which, request):
    _, frames = request.getfixturevalue(which)
    f = frames[-1]
    enc = GeometryMessage(*f.cable_xyz.shape[:2], f.string_pivot_xyz.shape[0])
    cls = type(enc.msg)
    in_plane = dataclasses.replace(f, cable_xyz=f.cable_xyz * [1, 0, 1])
    for g in (*frames[:3], f, in_plane, frames[1], in_plane):  # in and out of the plane, in turn
        got = cls.FromString(enc.encode(g.t_s, g.cable_xyz, g.string_pivot_xyz, g.string_end_xyz))
        sdk = geometry_scene(g.t_s, g.cable_xyz, g.string_pivot_xyz, g.string_end_xyz).encode()
        assert got == cls.FromString(sdk)
    assert cls.DESCRIPTOR.full_name == SceneUpdate.get_schema().name


def test_finite_check_equals_the_element_wise_one(wind_run):
    _, frames = wind_run
    f = frames[-1]
    big = np.full_like(f.cable_xyz, 1e308)  # finite values whose sum overflows
    cases = [
        f,
        dataclasses.replace(f, cable_xyz=big, energy_J=1e308, tension_N=1e308),
        dataclasses.replace(f, t_s=math.nan),
        dataclasses.replace(f, energy_J=math.inf),
        dataclasses.replace(f, tension_star=-math.inf),
        dataclasses.replace(f, cable_xyz=np.where(big > 0, -math.inf, 0.0)),
        dataclasses.replace(f, string_end_xyz=f.string_end_xyz * math.nan),
        dataclasses.replace(f, support_pull_N=np.array([math.inf])),
    ]
    assert mcap_sink._finite_rows(FrameBatch.of_frames(cases)).tolist() == [True, True] + [False] * 6


@pytest.mark.parametrize("where", ["cable_xyz", "energy_J"])
@pytest.mark.parametrize("batch", [None, 16])
def test_a_non_finite_frame_stops_the_run_and_is_not_written(wind_run, tmp_path, where, batch):
    """The frames before the bad one are written, it and those after it are not, and the recording
    ends with the error (frame by frame and in batches)."""
    sim, frames = wind_run
    bad = dataclasses.replace(frames[10], **{where: getattr(frames[10], where) * math.nan})
    path = tmp_path / "bad.mcap"
    with pytest.raises(SimulationError, match=r"non-finite values in the frame at t = .* \(step 30\)"):
        write(path, sim, [*frames[:10], bad, *frames[11:]], batch=batch, flush_every_s=100.0)
    rec = open_recording(path)
    assert rec.status == "failed" and not rec.truncated and len(rec.scalars) == 10
    assert rec.end_meta["frames"] == "10" and np.isfinite(rec.tension_N).all()
    assert rec.geometry_times_ns[-1] == fmt.t_ns(frames[9].t_s)  # the last good frame's shape


def test_the_file_is_flushed_every_second_of_simulated_time(wind_run, tmp_path):
    """While the run goes on, the file on disk holds every frame up to the last flush: a kill then
    loses at most `flush_every_s` of simulated time."""
    sim, frames = wind_run
    path = tmp_path / "live.mcap"
    sink = McapSink(path, flush_every_s=1.0)
    sink.begin(sim.info())
    assert open_recording(path).scalars == []  # header, metadata and static scene on disk at once
    for f in frames:
        sink.write(f)
        on_disk = open_recording(path)
        assert on_disk.truncated and f.t_s - 1.0 <= (on_disk.t_s[-1] if len(on_disk.t_s) else 0.0) <= f.t_s
    sink.end(sim.stats)
    assert open_recording(path).complete


def test_chunk_compression_changes_no_message(wind_run, tmp_path):
    sim, frames = wind_run
    got = {}
    for comp in ("zstd", "lz4", None):
        path = tmp_path / f"{comp}.mcap"
        write(path, sim, frames, compression=comp, flush_every_s=0.4)
        got[comp] = messages(path)
        with open(path, "rb") as fh:
            chunks = make_reader(fh).get_summary().chunk_indexes
        assert {c.compression for c in chunks} == {comp or ""}
        assert open_recording(path).complete
    assert got["zstd"] == got["lz4"] == got[None]
    with pytest.raises(InputError, match="compression"):
        McapSink(tmp_path / "x.mcap", compression="gzip")


def test_time_ranges_of_a_recording_are_its_frames(wind_run, tmp_path):
    """The statistics and every chunk index span exactly the times of the frames they hold."""
    sim, frames = wind_run
    path = tmp_path / "t.mcap"
    write(path, sim, frames, flush_every_s=0.3)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        times = [m.log_time for _, ch, m in reader.iter_messages(log_time_order=False) if ch.topic != fmt.TOPIC_STATIC]
    ns = fmt.t_ns_array([f.t_s for f in frames])
    stats = summary.statistics
    assert (stats.message_start_time, stats.message_end_time) == (0, int(ns[-1]))
    assert sorted(set(times)) == ns.tolist() and len(summary.chunk_indexes) > 3
    for ci in summary.chunk_indexes[1:]:  # the first holds the static scene at t = 0 too
        inside = [t for t in ns.tolist() if ci.message_start_time <= t <= ci.message_end_time]
        assert inside and inside[0] == ci.message_start_time and inside[-1] == ci.message_end_time


def test_bad_cadence_is_refused(tmp_path):
    for kw in ({"geometry_every": 0}, {"geometry_hz": -1.0}, {"geometry_hz": math.nan}):
        with pytest.raises(InputError, match="geometry"):
            McapSink(tmp_path / "x.mcap", **kw)
