"""Tower loads in the CSV (issue 20, part 6): tower_<k>_vertical_N, _longitudinal_N, _transverse_N for every tower,
equal to the frames' loads; a line of more than CSV_TOWERS_MAX towers keeps those of the largest static loads;
a replay of a recording made before tower loads existed has no tower columns."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from gallop_viz.cli.main import main
from gallop_viz.sinks import base
from gallop_viz.sinks.base import CSV_COLUMNS, CsvSink, csv_towers, run_batches_to_sinks
from solver import load_scenario, simulate

GOLDEN = Path(__file__).resolve().parents[3] / "recordings" / "golden" / "thesis-steady.mcap"


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def _run(sc, path):
    sim = simulate(sc)
    frames = []
    for batch in run_batches_to_sinks(sim.info(), sim.batches(), [CsvSink(path)], sim.stats):
        frames += list(batch.frames())
    return sim, frames


def test_every_towers_loads_equal_the_frames(tmp_path):
    sc = load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=3.0, cells_per_span=20)
    _, frames = _run(sc, tmp_path / "a.csv")
    head, rows = _read(tmp_path / "a.csv")
    names = [f"tower_{k}_{c}_N" for k in (1, 2, 3) for c in ("vertical", "longitudinal", "transverse")]
    assert head == [*CSV_COLUMNS, *names]
    loads = np.stack([f.tower_load_N for f in frames]).reshape(len(frames), -1)
    np.testing.assert_allclose(rows[:, len(CSV_COLUMNS) :], loads, rtol=1e-8, atol=1e-9)  # %.9g
    assert np.abs(loads).max() > 1000.0 and np.ptp(rows[:, head.index("tower_2_transverse_N")]) > 1.0


def test_a_line_of_sections_has_each_sections_tension_then_every_tower(tmp_path):
    sc = load_scenario("line-sections").with_overrides(t_end_s=0.5, cells_per_span=10)
    _, frames = _run(sc, tmp_path / "a.csv")
    head, rows = _read(tmp_path / "a.csv")
    n = len(sc.sections)
    assert head[len(CSV_COLUMNS) : len(CSV_COLUMNS) + n] == [f"section_{k + 1}_tension_N" for k in range(n)]
    towers = frames[0].tower_load_N.shape[0]
    assert towers == sum(p.n_spans for p in sc.sections) + 1 and head[-1] == f"tower_{towers}_transverse_N"
    np.testing.assert_allclose(
        rows[:, len(CSV_COLUMNS) + n :], np.stack([f.tower_load_N for f in frames]).reshape(len(frames), -1), rtol=1e-8
    )


def test_beyond_the_cap_the_towers_of_the_largest_static_loads(monkeypatch):
    """A made-up line of 7 towers, 4 kept: the dead ends (the tension along the line) and the two inner towers
    of the largest vertical load, in tower order; ties go to the lower number."""
    info = simulate(load_scenario("thesis-8m").with_overrides(t_end_s=0.1)).info()
    static = ((10.0, 100.0, 0.0), (20.0, 0.0, 1.0), (30.0, 0.0, 0.0), (20.0, 0.0, 5.0), (25.0, 0.0, 0.0))
    static += ((20.0, 0.0, 0.0), (10.0, -100.0, 0.0))
    info = dataclasses.replace(info, n_spans=6, static_tower_load_N=static)
    monkeypatch.setattr(base, "CSV_TOWERS_MAX", 4)
    assert csv_towers(info).tolist() == [0, 2, 4, 6]
    wind = tuple((v, h, 40.0 * (k == 3)) for k, (v, h, _) in enumerate(static))
    assert csv_towers(dataclasses.replace(info, static_tower_load_wind_N=wind)).tolist() == [0, 2, 3, 6]
    monkeypatch.setattr(base, "CSV_TOWERS_MAX", 7)
    assert csv_towers(info).tolist() == list(range(7))
    assert csv_towers(dataclasses.replace(info, static_tower_load_N=())).tolist() == []  # an old recording


def test_a_replay_of_an_old_recording_has_no_tower_columns(tmp_path, capsys):
    """recordings/golden/thesis-steady.mcap holds no tower loads: its replay's CSV has the other columns only."""
    out = tmp_path / "b.csv"
    assert main(["replay", str(GOLDEN), "--speed", "max", "--csv", str(out)]) == 0
    head, rows = _read(out)
    assert head == list(CSV_COLUMNS) and len(rows) == 1001
