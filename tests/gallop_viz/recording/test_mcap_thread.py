"""The MCAP sink's chunk thread writes the file the synchronous path writes, byte for byte: the same
records, chunks (closed by flushes and by size), message indexes, CRCs and summary; its CRC-32 is
zlib's; a non-finite frame stops the run with the frames before it written; a write that fails
raises instead of losing the file silently."""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import re
import time
import zlib

import numpy as np
import pytest
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from gallop_viz.recording import crc as mcap_crc
from gallop_viz.recording import sink as mcap_sink
from gallop_viz.recording import thread as mcap_thread
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.recording.writer import McapWriter
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario
from solver.errors import SimulationError

_UTC = re.compile(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00")


def test_crc32_is_zlibs():
    """The compiled CRC-32 and libz's, called from compiled code by address, give zlib.crc32."""
    rng = np.random.default_rng(3)
    t = mcap_crc.crc_tables()
    zcrc = mcap_crc.zlib_crc32_address()
    assert zcrc != 0  # libz is there on the machines gallop runs on; without it the compiled CRC serves
    for n in [*range(0, 40), 1000, 65_537]:
        data = rng.integers(0, 256, n, dtype=np.uint8)
        want = zlib.crc32(data.tobytes())
        assert int(mcap_crc.crc32(data, t)) == want
        assert int(mcap_crc.chunk_crc(data, zcrc, t)) == want == int(mcap_crc.chunk_crc(data, 0, t))


def record(tmp_path, scenario, thread: bool, frames=None, **kw) -> bytes:
    """The file a run writes (no run statistics: they hold wall times; the creation time masked)."""
    sim = Simulation(scenario)
    path = tmp_path / f"{scenario.name}-{thread}.mcap"
    sink = McapSink(path, scenario=scenario, command=["test"], thread=thread, **kw)
    for _ in run_to_sinks(sim.info(), iter(frames) if frames is not None else sim.frames(), [sink], None):
        pass
    assert (sink._thread is None) and sink.threaded == (thread and kw.get("compression") is None)
    return _UTC.sub(b"X" * 25, path.read_bytes())


def chunks(data: bytes, tmp_path) -> list[Chunk]:
    path = tmp_path / "read.mcap"
    path.write_bytes(data)
    with open(path, "rb") as fh:
        return [r for r in StreamReader(fh, validate_crcs=True, emit_chunks=True).records if isinstance(r, Chunk)]


@pytest.mark.parametrize(
    ("name", "overrides", "kw", "chunk_size"),
    [
        ("thesis-8m", {"t_end_s": 12.0, "cells_per_span": 40}, {"flush_every_s": 0.7, "batch": 9}, 40_000),
        ("gallop-thesis-10ms", {"t_end_s": 4.0}, {"geometry_every": 3, "flush_every_s": 0.5}, 8_000),
        ("line-sections", {"t_end_s": 3.0}, {"geometry_every": 7, "flush_every_s": 0.3}, 20_000),
    ],
)
def test_the_thread_writes_the_synchronous_paths_bytes(tmp_path, monkeypatch, name, overrides, kw, chunk_size):
    # small chunks: they are closed by size as well as by the flushes
    monkeypatch.setattr(mcap_sink, "McapWriter", functools.partial(McapWriter, chunk_size=chunk_size))
    sc = load_scenario(name).with_overrides(**overrides)
    sync, threaded = record(tmp_path, sc, False, **kw), record(tmp_path, sc, True, **kw)
    assert threaded == sync
    got = chunks(threaded, tmp_path)
    assert len(got) > 6 and max(len(c.data) for c in got) > chunk_size // 2  # many chunks, some closed by size
    assert open_recording(tmp_path / f"{sc.name}-True.mcap").complete


def test_frames_of_their_own_arrays_go_through_the_sinks_rows(tmp_path, monkeypatch):
    """The numpy path's frames are no FrameBlock's rows: the sink copies them into rows of its own
    (STAGING_ROWS a block), and the thread writes the synchronous path's bytes from there."""
    monkeypatch.setenv("GALLOP_KERNELS", "numpy")
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=6.0, cells_per_span=20)
    frames = list(Simulation(sc).frames())
    assert frames[0].block_row is None and len(frames) > 3 * mcap_sink.STAGING_ROWS
    kw = {"flush_every_s": 0.25, "batch": 10}
    assert record(tmp_path, sc, True, frames, **kw) == record(tmp_path, sc, False, frames, **kw)


def test_the_frame_of_a_flush_is_on_disk_before_the_next_frame_comes(tmp_path):
    """The sink counts the frames ready every READY_EVERY frames, but the one that ends a flush
    interval at once: if the run then stalls (or is killed), the file already holds it."""
    sim = Simulation(load_scenario("thesis-8m").with_overrides(t_end_s=3.0))
    frames = list(sim.frames())
    k = next(i for i, f in enumerate(frames) if f.t_s >= 0.5)  # the first flush's frame
    assert (k + 1) % mcap_sink.READY_EVERY
    sink = McapSink(tmp_path / "stall.mcap", flush_every_s=0.5, command=["test"])
    sink.begin(sim.info())
    for f in frames[: k + 1]:
        sink.write(f)
    deadline = time.monotonic() + 10.0
    while len(open_recording(tmp_path / "stall.mcap").scalars) < k + 1:  # the thread writes it soon
        assert time.monotonic() < deadline, "the flush's frame never reached the file"
        time.sleep(0.01)
    assert len(open_recording(tmp_path / "stall.mcap").scalars) == k + 1
    sink.end(None)


def test_big_frames_are_batched_to_fit_a_slot(tmp_path):
    """A long line's frames (12 spans of 200 cells: 58 KB each) go in batches of what a slot holds,
    on both paths alike."""
    sc = load_scenario("thesis-8m").with_overrides(cells_per_span=200, t_end_s=2.0)
    sc = dataclasses.replace(sc, line=dataclasses.replace(sc.line, n_spans=12), initial=(sc.initial[0],) * 12)
    sim = Simulation(sc)
    frames = list(sim.frames())
    per = 11 + frames[0].cable_xyz.size + 8 * 11
    sink = McapSink(tmp_path / "a.mcap", scenario=sc)
    for _ in run_to_sinks(sim.info(), iter(frames), [sink], None):
        pass
    assert sink.batch == mcap_thread.SLOT_BYTES // (8 * per) < 64
    assert record(tmp_path, sc, True, frames) == record(tmp_path, sc, False, frames)
    assert len(list(open_recording(tmp_path / "a.mcap").frames())) == len(frames)


def test_one_span_without_strings(tmp_path):
    """A line of one span has no suspension strings: empty string arrays go through the thread too."""
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=4.0, cells_per_span=30)
    sc = dataclasses.replace(sc, line=dataclasses.replace(sc.line, n_spans=1), initial=(sc.initial[0],))
    assert record(tmp_path, sc, True, flush_every_s=0.5) == record(tmp_path, sc, False, flush_every_s=0.5)
    assert len(open_recording(tmp_path / f"{sc.name}-True.mcap").scalars) > 100


@pytest.mark.parametrize("field", ["cable_xyz", "tension_N"])
def test_a_non_finite_frame_posted_to_the_thread_ends_the_run_there(tmp_path, field):
    """The bad frame (a NaN in its cable, or in its tension, which the synchronous path finds before
    the compiled pass) is found on the thread; the sink raises a few frames later, and the file holds
    the frames before it, as the synchronous path's does."""
    sim = Simulation(load_scenario("thesis-8m").with_overrides(t_end_s=10.0))
    frames = list(sim.frames())
    frames[150] = dataclasses.replace(frames[150], **{field: getattr(frames[150], field) * math.nan})
    got = {}
    for thread in (False, True):
        path = tmp_path / f"bad-{thread}.mcap"
        sink = McapSink(path, batch=16, flush_every_s=100.0, thread=thread, command=["test"])
        with pytest.raises(SimulationError, match=r"non-finite values in the frame at t = .* \(step 1500\)"):
            for _ in run_to_sinks(sim.info(), iter(frames), [sink], None):
                pass
        rec = open_recording(path)
        assert rec.status == "failed" and not rec.truncated and len(rec.scalars) == 150
        assert rec.end_meta["frames"] == "150" and rec.end_meta["geometry_frames"] == "150"
        assert "non-finite values in the frame at t = " in rec.end_meta["error"]
        got[thread] = _UTC.sub(b"", path.read_bytes())
    assert got[True] == got[False]


def test_a_failing_write_on_the_thread_raises(tmp_path):
    """Writes that fail (here: /dev/full under the file's descriptor) stop the thread's writing, and
    the sink raises OSError at a later frame, instead of running on to a file short of its frames."""
    sim = Simulation(load_scenario("thesis-8m").with_overrides(t_end_s=5.0, cells_per_span=20))
    info, frames = sim.info(), list(sim.frames())
    sink = McapSink(tmp_path / "full.mcap", flush_every_s=0.5)
    sink.begin(info)
    for f in frames[:5]:
        sink.write(f)
    full = os.open("/dev/full", os.O_WRONLY)
    os.dup2(full, sink.writer._fh.fileno())
    os.close(full)
    with pytest.raises(OSError, match=r"writing .*full\.mcap failed"):  # at a look after the flush
        for f in frames[5:]:
            sink.write(f)
            time.sleep(2e-3)  # the thread's turn
    assert sink.frames < len(frames)
    with pytest.raises(OSError):  # the file cannot be closed either
        sink.end(None)
