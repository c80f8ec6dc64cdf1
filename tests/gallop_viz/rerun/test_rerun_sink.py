"""The Rerun sink read back: entities, frame count, cable coordinates and tensions match the
solver's frames exactly (positions are stored as float32 by Rerun, so they must equal the float32
rounding of the frame's values; scalars are float64 and must be equal)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from gallop_viz.rerun.sink import RerunSink, span_path
from gallop_viz.sinks.base import Sink, run_to_sinks
from solver import Simulation, load_scenario


def test_memory_recording_holds_the_run(tmp_path):
    """The in-memory path (no file): the drained bytes hold the recording and its layout."""
    sim = Simulation(load_scenario("thesis-8m").with_overrides(t_end_s=0.2))
    rec = rr.RecordingStream("gallop-test", recording_id="mem")
    mem = rec.memory_recording()
    keep = Keep()
    for _ in run_to_sinks(sim.info(), sim.frames(), [keep, RerunSink(rec, close_on_end=False)], sim.stats):
        pass
    path = tmp_path / "mem.rrd"
    path.write_bytes(mem.drain_as_bytes())
    cols = read_columns(path)
    assert [v[0] for v in cols["/tension/horizontal"]["Scalars:scalars"]] == [f.tension_N for f in keep.frames]
    assert len(RrdReader(path).blueprints()) == 1


class Keep(Sink):
    def begin(self, info):
        self.info = info
        self.frames = []

    def write(self, frame):
        self.frames.append(frame)


def run(scenario: str, tmp_path: Path, t_end_s: float = 1.5, **sink_kw) -> tuple[Keep, Path]:
    """Run into a recording with a file sink (the sink closes the file at the end)."""
    sim = Simulation(load_scenario(scenario).with_overrides(t_end_s=t_end_s))
    return run_sim(sim, tmp_path, **sink_kw)


def run_sim(sim: Simulation, tmp_path: Path, **sink_kw) -> tuple[Keep, Path]:
    path = tmp_path / "run.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id="test")
    rec.set_sinks(rr.FileSink(str(path)))
    keep = Keep()
    for _ in run_to_sinks(sim.info(), sim.frames(), [keep, RerunSink(rec, **sink_kw)], sim.stats):
        pass
    return keep, path


def read_columns(path: Path) -> dict[str, dict[str, list]]:
    """entity path -> column name -> values of the temporal rows (all chunks, in time order);
    static rows (no time column) go under "static:<column>"."""
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n != "rerun.controls.RowId"]
        temporal = "sim_time" in names
        for name in names:
            col = batch.column(name)
            values = col.cast("int64").to_pylist() if name == "sim_time" else col.to_pylist()
            out[str(chunk.entity_path)][name if temporal else f"static:{name}"].extend(values)
    result = {}
    for entity, cols in out.items():
        if "sim_time" in cols:  # sort the temporal rows by time (chunks may come in any order)
            order = np.argsort(cols["sim_time"], kind="stable")
            cols = {k: (v if k.startswith("static:") else [v[i] for i in order]) for k, v in cols.items()}
        result[entity] = dict(cols)
    return result


def test_entities_frames_cable_and_tension_match_exactly(tmp_path):
    keep, path = run("thesis-asym", tmp_path)
    frames = keep.frames
    cols = read_columns(path)
    expected = {
        "/world",
        "/world/ground",
        "/world/towers",
        "/world/cross_arms",
        "/world/span_01/cable",
        "/world/span_02/cable",
        "/world/strings",
        "/tension/horizontal",
        "/tension/static",
        "/tension/slack",
        "/energy/total",
        "/strings/swing_deg",
        "/scenario",
    }
    assert expected <= set(cols)
    t_ns = np.array([f.t_s * 1e9 for f in frames])
    tension = cols["/tension/horizontal"]
    assert len(tension["sim_time"]) == len(frames)
    assert np.all(np.abs(np.array(tension["sim_time"]) - t_ns) < 1.0)  # the timeline's resolution is 1 ns
    assert tension["step"] == [f.step for f in frames]
    assert [v[0] for v in tension["Scalars:scalars"]] == [f.tension_N for f in frames]
    energy = cols["/energy/total"]
    assert [v[0] for v in energy["Scalars:scalars"]] == [f.energy_J for f in frames]
    for k in range(2):
        cable = cols["/" + span_path(k + 1)]
        assert cable["sim_time"] == tension["sim_time"]
        strips = cable["LineStrips3D:strips"]
        assert len(strips) == len(frames)
        for f, row in zip(frames, strips, strict=True):
            got = np.array(row[0], dtype=np.float32)
            assert got.shape == f.cable_xyz[k].shape
            assert np.array_equal(got, f.cable_xyz[k].astype(np.float32))
    strings = cols["/world/strings"]["LineStrips3D:strips"]
    for f, row in zip(frames, strings, strict=True):
        got = np.array(row, dtype=np.float32)  # (N - 1, 2, 3)
        want = np.stack([f.string_pivot_xyz, f.string_end_xyz], axis=1).astype(np.float32)
        assert np.array_equal(got, want)
    swing = cols["/strings/swing_deg"]["Scalars:scalars"]
    assert [v[0] for v in swing] == [float(f.string_swing_deg[0]) for f in frames]


def test_slack_marks_and_colour_follow_the_frames(tmp_path):
    keep, path = run("thesis-asym", tmp_path, t_end_s=1.0)  # starts slack (thesis Fig 5.5)
    frames = keep.frames
    slack_steps = [f.step for f in frames if f.slack]
    assert 0 < len(slack_steps) < len(frames)
    cols = read_columns(path)
    t_of_step = dict(zip(cols["/tension/horizontal"]["step"], cols["/tension/horizontal"]["sim_time"], strict=True))
    assert cols["/tension/slack"]["sim_time"] == [t_of_step[s] for s in slack_steps]
    colors = cols["/world/span_01/cable"]["LineStrips3D:colors"]
    red = [c[0] for c, f in zip(colors, frames, strict=True) if f.slack]
    blue = [c[0] for c, f in zip(colors, frames, strict=True) if not f.slack]
    assert len(set(red)) == 1 and len(set(blue)) == 1 and red[0] != blue[0]


def test_decimation_keeps_every_kth_and_the_last_frame(tmp_path):
    keep, path = run("thesis-8m", tmp_path, t_end_s=1.0, every=4, batch=5)
    steps = [f.step for f in keep.frames]
    want = steps[::4] + ([steps[-1]] if (len(steps) - 1) % 4 else [])
    assert read_columns(path)["/tension/horizontal"]["step"] == want


def test_static_geometry_logged_once_with_blueprint(tmp_path):
    keep, path = run("thesis-8m", tmp_path, t_end_s=0.3)
    reader = RrdReader(path)
    assert len(reader.blueprints()) == 1  # the default layout travels with the recording
    cols = read_columns(path)
    for entity in ("/world/towers", "/world/cross_arms", "/world/ground"):
        assert "sim_time" not in cols[entity]  # static: no time column
        assert all(len(v) == 1 for v in cols[entity].values())  # logged once
    towers = np.array(cols["/world/towers"]["static:LineStrips3D:strips"][0])
    g = keep.info.geometry
    # every tower's legs stand on the ground and meet at a peak above its cross-arm
    assert np.isclose(towers[..., 2].min(), g.ground_z)
    for top in g.tower_top:
        near = towers[np.abs(towers[:, 1, 0] - top[0]) < 1.0]
        assert near[:, :, 2].max() > top[2]


def test_one_span_line_has_no_strings(tmp_path):
    sc = load_scenario("thesis-8m")
    line = sc.line.__class__(**{**sc.line.__dict__, "n_spans": 1})
    sc = sc.__class__(**{**sc.__dict__, "line": line, "initial": sc.initial[:1]})
    _, path = run_sim(Simulation(sc.with_overrides(t_end_s=0.2)), tmp_path)
    cols = read_columns(path)
    assert "/world/span_01/cable" in cols and "/world/span_02/cable" not in cols
    assert "/world/strings" not in cols


@pytest.mark.parametrize("n_spans", [3])
def test_multi_span_line_draws_every_span_and_string(tmp_path, n_spans):
    sc = load_scenario("thesis-asym")
    line = sc.line.__class__(**{**sc.line.__dict__, "n_spans": n_spans})
    shapes = (sc.initial[0],) * (n_spans - 1) + (sc.initial[1],)
    sc = sc.__class__(**{**sc.__dict__, "line": line, "initial": shapes})
    keep, path = run_sim(Simulation(sc.with_overrides(t_end_s=0.3)), tmp_path)
    cols = read_columns(path)
    for k in range(1, n_spans + 1):
        assert len(cols["/" + span_path(k)]["LineStrips3D:strips"]) == len(keep.frames)
    last = np.array(cols["/world/strings"]["LineStrips3D:strips"][-1])
    assert last.shape == (n_spans - 1, 2, 3)
    # the strings hang from the inner towers' pivots
    assert np.allclose(last[:, 0, 0], np.arange(1, n_spans) * sc.line.span)
