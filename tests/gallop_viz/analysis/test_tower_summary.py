"""Tower loads in the summary and the sweep (issue 20, part 6): each tower's static load and the run's peak of
each component (largest magnitude, signed, with its time), against the frames themselves; a long line shows
the towers of the largest peaks and writes every tower to a table."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from gallop_viz.analysis.summary import SummarySink
from gallop_viz.analysis.towers import TowerLoadSink
from gallop_viz.cli.main import main
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate
from tests.gallop_viz.analysis.test_summary_edges import run_cli, summarise, toml_of


def _tower_lines(lines):
    return [line for line in lines if line.startswith("tower")]


def _brute_peaks(frames):
    """(peak (towers, 3), time) frame by frame in Python: the value of largest magnitude, the first to reach it."""
    loads = np.stack([f.tower_load_N for f in frames])
    t = np.array([f.t_s for f in frames])
    peak, at = np.zeros(loads.shape[1:]), np.zeros(loads.shape[1:])
    for k in range(loads.shape[1]):
        for j in range(3):
            i = max(range(len(frames)), key=lambda n: (abs(loads[n, k, j]), -n))
            peak[k, j], at[k, j] = loads[i, k, j], t[i]
    return peak, at


def test_thesis_steady_table_shows_the_static_loads(capsys):
    """thesis-steady at rest: the inner tower carries m g L = 3140.6 N down, the dead ends half of it and the
    horizontal tension 13978.4 N along the line, pulling inwards (+ at tower 1, - at tower 3)."""
    assert main(["run", "thesis-steady", "--t-end", "1", "--no-progress"]) == 0
    lines = _tower_lines(capsys.readouterr().out.splitlines())
    assert lines[0].startswith("towers       loads [N], static (at rest) -> peak")
    assert len(lines) == 4
    t1, t2, t3 = lines[1:]
    assert t2.startswith("tower 2      vertical 3140.6 -> 3140.6, longitudinal 0.0 -> 0.0, transverse 0.0 -> 0.0")
    assert t1.startswith("tower 1      vertical 1570.3 -> 1570.3, longitudinal 13978.4 -> 13978.4,")
    assert "longitudinal -13978.4 -> -13978.4" in t3


def test_a_released_line_shows_when_each_peak_came(capsys):
    """thesis-8m: the release loads the towers beyond their static loads; the inner tower's longitudinal load
    stays 0 to the display's resolution (the strings hang plumb: a symmetric release), so it has no time."""
    assert main(["run", "thesis-8m", "--no-progress"]) == 0
    t2 = _tower_lines(capsys.readouterr().out.splitlines())[2]
    assert re.match(r"tower 2      vertical 3140.6 -> 4\d{3}\.\d \(t = \d\.\d\d s\), longitudinal 0.0 -> 0.0, ", t2), t2


def test_peaks_and_times_are_the_frames_own():
    """gallop-thesis-10ms (galloping in wind) in batches: the folded peaks equal a frame-by-frame search, the
    static loads are the RunInfo's under the mean wind, and the table prints both."""
    sim = simulate(load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=6.0, cells_per_span=20))
    info = sim.info()
    summary, towers = SummarySink(), TowerLoadSink()
    frames = []
    for batch in run_batches_to_sinks(info, sim.batches(), [summary, towers], sim.stats):
        frames += list(batch.frames())
    peak, at = _brute_peaks(frames)
    np.testing.assert_array_equal(summary.towers.peak, peak)
    np.testing.assert_array_equal(summary.towers.peak_t_s, at)
    np.testing.assert_array_equal(towers.peaks.peak, peak)
    assert towers.peaks.largest() == tuple(np.abs(peak).max(axis=0))
    lines = _tower_lines(summary.lines())
    assert "under the mean wind" in lines[0] and len(lines) == 4
    static = np.array(info.static_tower_load_wind_N)
    want = f"transverse {static[1, 2]:.1f} -> {peak[1, 2]:.1f} (t = {at[1, 2]:.2f} s)"
    assert want in lines[2], lines[2]


def test_a_long_line_shows_the_largest_peaks_and_writes_every_tower(tmp_path):
    text = toml_of(
        "gallop-thesis-10ms", ("n_spans = 2", "n_spans = 14"), ("cells_per_span = 40", "cells_per_span = 10")
    )
    sink = summarise(text, t_end_s=1.0)
    lines = _tower_lines(sink.lines())
    assert len(lines) == 7 and "10 more" in lines[-1] and "--csv" in lines[-1]
    sink.tower_table_path = tmp_path / "towers.csv"
    lines = _tower_lines(sink.lines())
    rows = list(csv.DictReader(sink.tower_table_path.open()))
    assert [int(r["tower"]) for r in rows] == list(range(1, 16)) and str(sink.tower_table_path) in lines[-1]
    peaks = np.array([[float(r[f"peak_{c}_N"]) for c in ("vertical", "longitudinal", "transverse")] for r in rows])
    np.testing.assert_array_equal(peaks, sink.towers.peak)
    largest = np.abs(peaks).max(axis=1)
    shown = [int(re.match(r"tower (\d+) ", line)[1]) for line in lines[1:-1]]
    assert sorted(largest[np.array(shown) - 1]) == sorted(largest)[-5:]  # the five of the largest peaks
    assert shown == sorted(shown) and {1, 15} <= set(shown)  # the dead ends carry the tension


def test_gallop_run_writes_the_tower_table_beside_the_csv(capsys, tmp_path):
    edits = ("n_spans = 2", "n_spans = 12"), ("cells_per_span = 40", "cells_per_span = 10")
    out = tmp_path / "run.csv"
    code, lines = run_cli(capsys, tmp_path, toml_of("gallop-thesis-10ms", *edits), "--t-end", "1", "--csv", str(out))
    table = Path(f"{out}.towers.csv")
    assert code == 0 and f"every tower in {table}" in _tower_lines(lines)[-1]
    assert len(list(csv.DictReader(table.open()))) == 13


@pytest.mark.parametrize("name", ["thesis-8m", "gallop-thesis-10ms"])
def test_a_sweep_case_reports_the_peak_tower_loads(name):
    """The sweep's columns: the largest magnitude of each component over every tower and frame."""
    from gallop_viz.sweep.run import run_case
    from solver.scenario import scenario_to_dict

    sc = load_scenario(name).with_overrides(t_end_s=2.0, cells_per_span=20)
    row = run_case(scenario_to_dict(sc), name)
    assert row["status"] == "ok", row
    frames = list(simulate(sc).frames())
    want = np.abs(np.stack([f.tower_load_N for f in frames])).max(axis=(0, 1))
    got = [row[f"peak_tower_{c}_N"] for c in ("vertical", "longitudinal", "transverse")]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert got[1] == pytest.approx(max(f.tension_N for f in frames), rel=1e-12)  # a dead end: the horizontal tension
    assert (got[2] > 100.0) == (name == "gallop-thesis-10ms")  # transverse only in wind
