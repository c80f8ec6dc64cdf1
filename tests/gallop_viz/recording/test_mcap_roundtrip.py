"""MCAP recordings: write a run, read it back exactly; the file is a standard, indexed MCAP."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from gallop_viz.cli.main import main
from gallop_viz.recording import format as fmt
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario, shipped_names
from solver.errors import SimulationError
from solver.scenario import parse_scenario, scenario_to_toml


def record(path, scenario, geometry_every=1, frames_filter=None):
    """Run `scenario` into an McapSink; return (info, frames as the sinks saw them)."""
    sim = Simulation(scenario)
    info = sim.info()
    frames = sim.frames() if frames_filter is None else frames_filter(sim.frames())
    sink = McapSink(path, scenario=scenario, geometry_every=geometry_every)
    seen = list(run_to_sinks(info, frames, [sink], sim.stats))
    return info, seen, sim


def assert_frames_equal(a, b):
    assert len(a) == len(b)
    for fa, fb in zip(a, b, strict=True):
        for f in (f for f in dataclasses.fields(fa) if f.compare):  # block_row: where the arrays live
            x, y = getattr(fa, f.name), getattr(fb, f.name)
            assert np.array_equal(x, y), f"{f.name} differs at t = {fa.t_s} s"


@pytest.fixture(scope="module")
def asym_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("mcap") / "asym.mcap"
    sc = load_scenario("thesis-asym").with_overrides(t_end_s=4.0, cells_per_span=40)
    info, frames, sim = record(path, sc)
    return path, sc, info, frames, sim


def test_round_trip_every_frame_time_geometry_and_tension_equal(asym_run):
    path, sc, info, frames, _ = asym_run
    rec = open_recording(path)
    assert rec.complete and rec.status == "complete" and not rec.truncated
    back = list(rec.frames())
    assert_frames_equal(frames, back)  # bit for bit: t, geometry, strings, tension, energy, slack
    assert any(f.slack for f in back)  # the asymmetric case starts slack: the flag survives
    for f in dataclasses.fields(info):
        if f.name != "geometry":
            assert getattr(rec.info, f.name) == getattr(info, f.name), f.name
    for f in dataclasses.fields(info.geometry):
        assert np.array_equal(getattr(rec.info.geometry, f.name), getattr(info.geometry, f.name)), f.name


def test_recorded_scenario_reruns_the_same_case(asym_run):
    path, sc, _, frames, _ = asym_run
    rec = open_recording(path)
    again = parse_scenario(tomllib.loads(rec.scenario_toml), sc.name, sc.source)
    assert again == sc
    rerun = list(Simulation(again).frames())
    assert np.array_equal([f.tension_N for f in rerun], rec.tension_N)


def test_end_statistics_are_the_solvers(asym_run):
    path, _, _, _, sim = asym_run
    st = open_recording(path).stats()
    assert st.steps == sim.stats.steps
    assert st.tension_max_star == sim.stats.tension_max_star
    assert st.slack_intervals_star == sim.stats.slack_intervals_star


@pytest.mark.parametrize("name", shipped_names())
def test_scenario_toml_round_trip(name):
    sc = load_scenario(name)
    for variant in (sc, sc.with_overrides(cfl=0.5, t_end_s=1.5, every_s=0.1, cells_per_span=37)):
        assert parse_scenario(tomllib.loads(scenario_to_toml(variant)), name, sc.source) == variant


def test_decimated_geometry_holds_the_last_shape_and_ends_on_the_final_one(tmp_path):
    path = tmp_path / "dec.mcap"
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=1.0, cells_per_span=20)
    _, frames, _ = record(path, sc, geometry_every=4)
    rec = open_recording(path)
    back = list(rec.frames())
    assert [f.tension_N for f in back] == [f.tension_N for f in frames]  # scalars at every frame
    assert len(rec.geometry_times_ns) == len(range(0, len(frames), 4)) + ((len(frames) - 1) % 4 != 0)
    for k, f in enumerate(back[:-1]):
        assert np.array_equal(f.cable_xyz, frames[k - k % 4].cable_xyz)
    assert np.array_equal(back[-1].cable_xyz, frames[-1].cable_xyz)


def test_standard_mcap_reader_sees_an_indexed_file_with_the_documented_channels(asym_run):
    path = asym_run[0]
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes  # indexed: seekable by Foxglove
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert topics == {
            fmt.TOPIC_STATIC: "foxglove.SceneUpdate",
            fmt.TOPIC_GEOMETRY: "foxglove.SceneUpdate",
            fmt.TOPIC_SCALARS: "gallop.v2.Scalars",
        }
        schema = next(s for s in summary.schemas.values() if s.name == "gallop.v2.Scalars")
        assert schema.encoding == "protobuf"  # decoded here with protobuf alone, from the file's own descriptors
        pool = descriptor_pool.DescriptorPool()
        for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(fd)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("gallop.v2.Scalars"))
        msgs = [cls.FromString(m.data) for _, _, m in reader.iter_messages(topics=[fmt.TOPIC_SCALARS])]
        frames = asym_run[3]
        assert [m.tension_N for m in msgs] == [f.tension_N for f in frames]
        assert [(m.step, m.t_s, m.energy_J, m.slack) for m in msgs] == [
            (f.step, f.t_s, f.energy_J, f.slack) for f in frames
        ]
        assert [list(m.support_pull_N) for m in msgs] == [f.support_pull_N.tolist() for f in frames]
        names = {m.name for m in reader.iter_metadata()}
        assert names == {fmt.META_RECORDING, fmt.META_RUN, fmt.META_END}
    assert summary.statistics.message_count == 1 + 2 * len(asym_run[3])


def test_nan_mid_run_stops_with_a_message_and_leaves_a_valid_recording(tmp_path):
    path = tmp_path / "nan.mcap"
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=2.0, cells_per_span=20)

    def poison(frames):
        for k, f in enumerate(frames):
            yield dataclasses.replace(f, tension_N=float("nan")) if k == 30 else f

    with pytest.raises(SimulationError, match="non-finite"):
        record(path, sc, frames_filter=poison)
    rec = open_recording(path)
    assert not rec.truncated and rec.status == "failed" and "non-finite" in rec.end_meta["error"]
    assert len(rec.scalars) == 30
    assert np.isfinite(rec.tension_N).all()


def test_gallop_run_mcap_default_path_and_info(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "thesis-6m", "--t-end", "0.5", "--mcap", "--no-progress", "--cells-per-span", "20"]) == 0
    files = list((tmp_path / "recordings" / "runs").glob("thesis-6m-*.mcap"))
    assert len(files) == 1
    out = capsys.readouterr().out
    assert files[0].name in out
    rec = open_recording(files[0])
    assert json.loads(rec.run_meta["overrides"]) == {"cells_per_span": 20, "t_end_s": 0.5}
    assert main(["info", str(files[0])]) == 0
    out = capsys.readouterr().out
    for word in ("status       complete", "thesis-6m", "/gallop/scalars", "gallop.v2.Scalars", "20 cells/span"):
        assert word in out
    assert main(["info", str(files[0]), "--scenario"]) == 0
    toml_text = capsys.readouterr().out
    assert tomllib.loads(toml_text)["numerics"]["cells_per_span"] == 20


def test_format_1_recordings_with_json_scalars_are_still_read():
    """data/ref-format1.mcap: the thesis-steady golden as written in format 1 (JSON scalars) until session 11
    regenerated the goldens: the reader takes both formats."""
    path = Path(__file__).resolve().parent / "data" / "ref-format1.mcap"
    rec = open_recording(path)
    assert rec.recording_meta["format_version"] == "1" and rec.channels[fmt.TOPIC_SCALARS].encoding == "json"
    assert rec.channels[fmt.TOPIC_SCALARS].schema == "gallop.Scalars.v1" and rec.complete
    frames = list(rec.frames())
    assert len(frames) == len(rec.scalars) == 1001 and frames[-1].tension_N == rec.tension_N[-1] > 0


def test_format_2_recordings_of_the_former_writer_are_still_read(capsys):
    """data/ref-format2.mcap: written by gallop's former hand-written MCAP writer (main at ae98ed6) for
    thesis-asym, 1 s, 16 cells a span, geometry every 3rd frame. Read as it was, its frames are those of a
    run of the scenario it holds with the numerics of then (upwind before session 11 changed its slack ends and
    its tension to mid-step: the first 0.4 s, before the strings swing far, agree to 1e-3 of the peak)."""
    path = Path(__file__).resolve().parent / "data" / "ref-format2.mcap"
    rec = open_recording(path)
    assert rec.format_version == 2 and rec.complete and rec.channels[fmt.TOPIC_SCALARS].schema == "gallop.v2.Scalars"
    frames = list(rec.frames())
    assert len(frames) == len(rec.scalars) == rec.channels[fmt.TOPIC_SCALARS].messages > 30
    assert len(rec.geometry_times_ns) == len(range(0, len(frames), 3)) + ((len(frames) - 1) % 3 != 0)
    sc = parse_scenario(tomllib.loads(rec.scenario_toml), "thesis-asym", "recording")
    again = list(Simulation(sc).frames())
    T = np.array([f.tension_N for f in again])
    early = np.array([f.t_s for f in again]) <= 0.4
    assert len(again) == len(frames) and np.abs(rec.tension_N - T)[early].max() <= 1e-3 * T.max()
    assert np.array_equal(np.array([f.tension_N for f in frames]), rec.tension_N)
    for k, f in enumerate(frames):  # the held shape is that of the last geometry frame
        assert np.abs(f.cable_xyz - again[k - k % 3 if k < len(frames) - 1 else k].cable_xyz).max() <= 0.05
    assert main(["info", str(path)]) == 0
    assert "gallop-mcap format 2" in capsys.readouterr().out
