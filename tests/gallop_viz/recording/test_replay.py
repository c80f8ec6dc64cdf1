"""Replay: a recording fed through sinks gives them what the live run gave them."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from gallop_viz.cli.main import main
from gallop_viz.cli.replay import replay
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import Sink, run_to_sinks
from solver import Simulation, load_scenario


class Collect(Sink):
    def begin(self, info):
        self.info, self.frames, self.ended = info, [], None

    def write(self, frame):
        self.frames.append(frame)

    def end(self, stats, error=None):
        self.ended = (stats, error)


def _live(tmp_path, *extra_sinks, **overrides):
    sc = load_scenario("thesis-asym").with_overrides(t_end_s=3.0, cells_per_span=30, **overrides)
    sim = Simulation(sc)
    live = Collect()
    path = tmp_path / "run.mcap"
    # geometry at every frame (the default display cadence holds the shape between geometry frames)
    mcap = McapSink(path, scenario=sc, geometry_every=1)
    for _ in run_to_sinks(sim.info(), sim.frames(), [live, mcap, *extra_sinks], sim.stats):
        pass
    return path, live, sim


def test_replay_gives_a_sink_the_live_runs_info_frames_and_stats(tmp_path):
    path, live, sim = _live(tmp_path)
    again = Collect()
    n = sum(1 for _ in replay(open_recording(path), [again]))
    assert n == len(live.frames) == len(again.frames)
    assert again.info.scenario_name == live.info.scenario_name and again.info.dt_s == live.info.dt_s
    for a, b in zip(live.frames, again.frames, strict=True):
        for f in (f for f in dataclasses.fields(a) if f.compare):  # block_row: where the arrays live
            assert np.array_equal(getattr(a, f.name), getattr(b, f.name)), f.name
    stats, error = again.ended
    assert error is None and stats.tension_max_star == sim.stats.tension_max_star
    assert stats.slack_intervals_star == sim.stats.slack_intervals_star


def _rrd_rows(path):
    """Every logged row of an .rrd but its wall-clock properties: (entity, static, columns), sorted."""
    from rerun.chunk import RrdReader

    rows = []
    for ch in RrdReader(str(path)).stream().to_chunks():
        if ch.entity_path == "/__properties":  # the recording's wall-clock start time
            continue
        rb = ch.to_record_batch()
        names = sorted(n for n in rb.schema.names if n != "rerun.controls.RowId" and not n.startswith("log_"))
        cols = {
            n: rb.column(n).cast("int64").to_pylist() if n == "sim_time" else rb.column(n).to_pylist() for n in names
        }
        for i in range(rb.num_rows):
            rows.append((ch.entity_path, ch.is_static, repr([(n, cols[n][i]) for n in names])))
    return sorted(rows)


def test_replay_into_the_rerun_sink_reproduces_the_live_runs_recording(tmp_path):
    rr = pytest.importorskip("rerun")
    from gallop_viz.rerun.sink import RerunSink

    live_rrd, replay_rrd = tmp_path / "live.rrd", tmp_path / "replay.rrd"
    stream = rr.RecordingStream("gallop-live")
    stream.save(str(live_rrd))
    path, live, _ = _live(tmp_path, RerunSink(stream))
    stream = rr.RecordingStream("gallop-replay")
    stream.save(str(replay_rrd))
    for _ in replay(open_recording(path), [RerunSink(stream)]):
        pass
    a, b = _rrd_rows(live_rrd), _rrd_rows(replay_rrd)
    assert len(a) > 6 * len(live.frames)  # 2 cables, strings, swing, tension, energy per frame
    assert a == b


def test_replay_cli_writes_the_same_csv_as_the_run(tmp_path, capsys):
    mcap, run_csv, replay_csv = tmp_path / "r.mcap", tmp_path / "run.csv", tmp_path / "replay.csv"
    argv = ["run", "thesis-15m", "--t-end", "2", "--cells-per-span", "25", "--no-progress"]
    # geometry at every frame: the CSV's extremes of the cable come from it
    assert main([*argv, "--mcap", str(mcap), "--mcap-geometry-every", "1", "--csv", str(run_csv)]) == 0
    run_out = capsys.readouterr().out
    assert main(["replay", str(mcap), "--csv", str(replay_csv)]) == 0
    replay_out = capsys.readouterr().out
    assert list(csv.reader(run_csv.open())) == list(csv.reader(replay_csv.open()))
    # the same summary: tension extremes and slack come from the recorded solver statistics
    for key in ("tension ", "slack ", "displacement ", "energy "):
        line = next(ln for ln in run_out.splitlines() if ln.startswith(key))
        assert line in replay_out.splitlines()


def test_replay_to_rrd_names_the_file_once_it_is_complete(tmp_path, capsys):
    """`gallop replay X.mcap --rrd Y.rrd`: the Rerun worker closes the .rrd after the replay's frames;
    the command waits for that, then names it, and the file holds every frame."""
    from tests.gallop_viz.rerun.test_rerun_sink import read_columns

    path, live, _ = _live(tmp_path)
    rrd = tmp_path / "replay.rrd"
    assert main(["replay", str(path), "--rrd", str(rrd)]) == 0
    out = capsys.readouterr().out
    assert f"rrd          {rrd} ({len(live.frames)} frames" in out
    steps = read_columns(rrd)["/tension/horizontal"]["step"]
    assert steps == [f.step for f in live.frames]
