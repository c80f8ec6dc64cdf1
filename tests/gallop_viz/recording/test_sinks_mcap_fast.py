"""The MCAP sink's fast paths write what the plain ones would: the /gallop/scalars protobuf messages of
a batch decode to `scalars_message` of each frame, the batch finiteness check equals the element-wise
one, a bad frame held back stops the run where it is, and the chunk compression changes nothing a
reader sees (the same channels, schemas, messages and metadata)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from gallop_viz.recording import format as fmt
from gallop_viz.recording import records as mcap_records
from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording import sink as mcap_sink
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import GeometryEncoder, McapSink, _values, scalars_message
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario
from solver.errors import InputError


@pytest.fixture(scope="module")
def wind_run():
    sim = Simulation(load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=3.0))
    return sim, list(sim.frames())


def scalars_class(name=fmt.SCALARS_SCHEMA_NAME):
    """The message class from the schema's FileDescriptorSet, with protobuf alone."""
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(mcap_scalars.schema_data(name)).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def encoded(frames):
    """The sink's encoding of a batch of frames (as `McapSink._write_pending` calls it)."""
    v = _values(frames)
    swing = np.stack([f.string_swing_deg for f in frames])
    pull = np.stack([f.support_pull_N for f in frames])
    sections = None
    if frames[0].section_tension_N is not None:
        sections = np.stack([np.stack([f.section_tension_N, f.section_tension_star]) for f in frames])
    return mcap_scalars.encode_batch(v[:, 0], v[:, 2:], v[:, 1], swing, pull, sections)


def same(a, b):
    """Dicts equal, NaN equal to NaN."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def test_scalars_messages_decode_to_the_frames_values(wind_run):
    _, frames = wind_run
    cls = scalars_class()
    got = [mcap_scalars.to_dict(cls.FromString(m)) for m in encoded(frames)]
    assert len(got) == len(frames) and all(same(g, scalars_message(f)) for g, f in zip(got, frames, strict=True))
    assert (
        mcap_scalars.encode_batch(np.zeros(0), np.zeros((0, 9)), np.zeros(0), np.zeros((0, 1)), np.zeros((0, 1))) == []
    )
    assert encoded(frames[:1]) == encoded(frames[:3])[:1]
    f = frames[-1]
    odd = [
        [dataclasses.replace(f, slack=True, tension_N=0.0, tension_star=-0.0, t_s=1e-7, energy_J=1e300)],
        [dataclasses.replace(f, string_swing_deg=np.array([]), support_pull_N=np.array([], dtype=np.float32))],
        [dataclasses.replace(f, step=np.int64(2**40), t_s=np.float64(2.5), y_drift_star=np.float32(0.1))],
        [dataclasses.replace(f, section_tension_N=np.array([1.5, 2.0]), section_tension_star=np.array([0.3, 0.4]))],
        [dataclasses.replace(f, energy_star=math.nan, t_star=math.inf, y_drift_star=-math.inf, work_in_J=-5e-324)],
        [dataclasses.replace(f, string_swing_deg=np.array([math.nan]), support_pull_N=np.array([-1e-300]))],
    ]
    for batch in odd:
        (msg,) = encoded(batch)
        assert same(mcap_scalars.to_dict(cls.FromString(msg)), scalars_message(batch[0]))
    # the protobuf runtime's own (canonical) encoding of a frame decodes to the same message
    ref = cls(**{k: v for k, v in scalars_message(f).items()})
    assert cls.FromString(ref.SerializeToString()) == cls.FromString(encoded([f])[0])


def test_scalars_schema_names_and_versions():
    assert fmt.SCALARS_SCHEMA_NAME == f"gallop.v{fmt.FORMAT_VERSION}.Scalars"
    assert scalars_class("gallop.v7.Scalars").DESCRIPTOR.full_name == "gallop.v7.Scalars"
    versions = [fmt.scalars_schema_version(n) for n in ("gallop.Scalars.v1", "gallop.v2.Scalars", "gallop.v12.Scalars")]
    assert versions == [1, 2, 12]
    for bad in ("gallop.Scalars.v2", "gallop.v1.Scalars", "gallop.vx.Scalars", "other.v2.Scalars", "gallop.v2.Other"):
        assert fmt.scalars_schema_version(bad) is None


def finite_each(f):
    """The element-wise reference of the check."""
    scalars = (f.t_s, f.tension_N, f.tension_star, f.energy_J)
    arrays = (f.cable_xyz, f.string_end_xyz, f.support_pull_N)
    return all(math.isfinite(x) for x in scalars) and all(bool(np.isfinite(a).all()) for a in arrays)


def first_bad(frames):
    """The record writer's verdict on a batch: the index of its first non-finite frame, or -1."""
    v = _values(frames)
    arrays = [np.stack([getattr(g, name) for g in frames]) for name in mcap_sink.BLOCK_FIELDS]
    consts, bounds = GeometryEncoder(arrays[0].shape[1]).layout(arrays[0].shape[1], arrays[1].shape[1])
    out = np.empty(mcap_records.batch_bound(len(frames), consts, arrays[0].shape, arrays[1].shape[1], 0), np.uint8)
    geo = np.ones(len(frames), dtype=bool)
    ns = np.arange(len(frames))
    ids, sequence = (1, 2), np.zeros(3, dtype=np.int64)  # next sequence number by channel id, as McapWriter keeps it
    return mcap_records.write_frames(out, 0, geo, ns, v, *arrays, None, consts, bounds, ids, sequence)[-1]


def test_finite_check_equals_the_element_wise_one(wind_run):
    _, frames = wind_run
    f = frames[-1]
    big = np.full_like(f.cable_xyz, 1e308)  # finite values whose sum overflows
    cases = [
        f,
        dataclasses.replace(f, cable_xyz=big),
        dataclasses.replace(f, t_s=math.nan),
        dataclasses.replace(f, energy_J=math.inf),
        dataclasses.replace(f, tension_star=-math.inf),
        dataclasses.replace(f, cable_xyz=np.where(big > 0, -math.inf, 0.0)),
        dataclasses.replace(f, string_end_xyz=f.string_end_xyz * math.nan),
        dataclasses.replace(f, support_pull_N=np.array([math.inf])),
    ]
    fast = [first_bad([g]) == -1 for g in cases]
    assert fast == [finite_each(g) for g in cases] == [True, True] + [False] * 6
    assert first_bad(cases[:2] + cases[3:5]) == 2 and first_bad(cases[:2]) == -1


@pytest.mark.parametrize("where", ["cable_xyz", "energy_J"])
def test_a_non_finite_frame_held_back_stops_the_run_and_is_not_written(wind_run, tmp_path, where):
    """The arrays are checked per batch, the scalars per frame: either way the frames before the bad
    one are written, it and those after it are not, and the recording ends with the error."""
    sim, frames = wind_run
    bad = dataclasses.replace(
        frames[10], **{where: frames[10].cable_xyz * math.nan if where == "cable_xyz" else math.nan}
    )
    path = tmp_path / "bad.mcap"
    sink = McapSink(path, batch=64, flush_every_s=100.0)
    with pytest.raises(mcap_sink.SimulationError, match=r"non-finite values in the frame at t = .* \(step 30\)"):
        for _ in run_to_sinks(sim.info(), iter([*frames[:10], bad, *frames[11:]]), [sink], sim.stats):
            pass
    rec = open_recording(path)
    assert rec.status == "failed" and not rec.truncated and len(rec.scalars) == 10
    assert rec.end_meta["frames"] == "10" and np.isfinite(rec.tension_N).all()


def messages(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        channels = sorted(
            (c.topic, c.message_encoding, summary.schemas[c.schema_id].data) for c in summary.channels.values()
        )
        msgs = [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    for m in meta.values():
        m.pop("created_utc", None)
    return channels, msgs, meta


def test_chunk_compression_changes_no_message(wind_run, tmp_path):
    sim, frames = wind_run
    got = {}
    for comp in ("zstd", "lz4", None):
        path = tmp_path / f"{comp}.mcap"
        sink = McapSink(path, compression=comp, command=["t"], flush_every_s=0.4)
        for _ in run_to_sinks(sim.info(), iter(frames), [sink], sim.stats):
            pass
        got[comp] = messages(path)
        rec = open_recording(path)
        assert rec.complete and len(rec.scalars) == len(frames)
    assert got["zstd"] == got["lz4"] == got[None]
    assert mcap_sink.CHUNK_COMPRESSION in ("zstd", "lz4", None)
    with pytest.raises(InputError, match="compression"):
        McapSink(tmp_path / "x.mcap", compression="gzip")


def test_time_ranges_of_a_recording_are_its_frames(wind_run, tmp_path):
    """The batches' records are committed as ordered (their time range from their ends): the
    statistics and every chunk index span exactly the times of the frames they hold."""
    sim, frames = wind_run
    path = tmp_path / "t.mcap"
    sink = McapSink(path, flush_every_s=0.3, batch=7)
    for _ in run_to_sinks(sim.info(), iter(frames), [sink], sim.stats):
        pass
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
