"""The MCAP sink's fast paths write what the plain ones wrote: the /gallop/scalars texts equal
json.dumps of `scalars_message`, the finiteness check equals the element-wise one, and the chunk
compression changes nothing a reader sees (the same channels, schemas, messages and metadata)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader

from gallop_viz import mcap_sink
from gallop_viz.mcap_reader import open_recording
from gallop_viz.mcap_sink import McapSink, _finite, _finite_each, scalars_json_many, scalars_message
from gallop_viz.sinks import run_to_sinks
from solver import Simulation, load_scenario
from solver.errors import InputError


@pytest.fixture(scope="module")
def wind_run():
    sim = Simulation(load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=3.0))
    return sim, list(sim.frames())


def reference(frames):
    return [json.dumps(scalars_message(f)).encode() for f in frames]


def test_scalars_texts_equal_json_dumps(wind_run):
    _, frames = wind_run
    assert scalars_json_many(frames) == reference(frames) and scalars_json_many([]) == []
    f = frames[-1]
    odd = [
        dataclasses.replace(f, slack=True, tension_N=0.0, tension_star=-0.0, t_s=1e-7, energy_J=1e300),
        dataclasses.replace(f, string_swing_deg=np.array([]), support_pull_N=np.array([], dtype=np.float32)),
        dataclasses.replace(f, step=np.int64(7), t_s=np.float64(2.5), y_drift_star=np.float32(0.1)),
        dataclasses.replace(f, section_tension_N=np.array([1.5, 2.0]), section_tension_star=np.array([0.3, 0.4])),
    ]
    assert scalars_json_many(odd) == reference(odd)
    for name, bad in (("energy_star", math.nan), ("t_star", math.inf), ("y_drift_star", -math.inf)):
        g = dataclasses.replace(f, **{name: bad})
        assert scalars_json_many([f, g]) == reference([f, g])  # NaN / Infinity as json writes them
    g = dataclasses.replace(f, string_swing_deg=np.array([math.nan, 1.0]))
    assert scalars_json_many([g]) == reference([g])


def test_finite_check_equals_the_element_wise_one(wind_run):
    _, frames = wind_run
    f = frames[-1]
    big = np.full_like(f.cable_xyz, 1e308)  # finite values whose sum overflows
    cases = [
        f,
        dataclasses.replace(f, cable_xyz=big),
        dataclasses.replace(f, t_s=math.nan),
        dataclasses.replace(f, energy_J=math.inf),
        dataclasses.replace(f, cable_xyz=np.where(big > 0, -math.inf, 0.0)),
        dataclasses.replace(f, string_end_xyz=f.string_end_xyz * math.nan),
        dataclasses.replace(f, support_pull_N=np.array([math.inf])),
    ]
    with np.errstate(over="ignore"):  # the sum that overflows (a warning, not an error)
        fast = [_finite(g) for g in cases]
    assert fast == [_finite_each(g) for g in cases] == [True, True] + [False] * 5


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
