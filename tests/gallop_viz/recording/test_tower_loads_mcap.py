"""Tower loads in MCAP recordings (issue 20, part 6): three repeated fields of the scalars message, read back as
Frame.tower_load_N (and Recording.tower_load_N) equal to what was written; the static loads in the RunInfo;
recordings made before tower loads existed read None; a replay's CSV carries the run's tower columns."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from gallop_viz.cli.main import main
from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate

GOLDEN = Path(__file__).resolve().parents[3] / "recordings" / "golden"
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def wind_recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("towers") / "wind.mcap"
    sc = load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=3.0, cells_per_span=20)
    sim = simulate(sc)
    info = sim.info()
    frames = []
    sink = McapSink(path, scenario=sc, geometry_every=1)
    for batch in run_batches_to_sinks(info, sim.batches(), [sink], sim.stats):
        frames += list(batch.frames())
    return path, info, frames


def test_round_trip_of_every_towers_loads(wind_recording):
    path, info, frames = wind_recording
    rec = open_recording(path)
    back = list(rec.frames())
    want = np.stack([f.tower_load_N for f in frames])
    assert want.shape == (len(frames), 3, 3) and np.abs(want[..., 2]).max() > 100.0  # the wind blows the line
    got = np.stack([f.tower_load_N for f in back])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rec.tower_load_N, want, rtol=1e-12, atol=1e-12)
    assert rec.info.static_tower_load_N == info.static_tower_load_N
    assert rec.info.static_tower_load_wind_N == info.static_tower_load_wind_N and info.static_tower_load_wind_N
    assert set(mcap_scalars.TOWERS) <= set(rec.scalars[0])


@pytest.mark.parametrize("path", [*sorted(GOLDEN.glob("*.mcap")), DATA / "ref-format2.mcap"], ids=lambda p: p.stem)
def test_recordings_without_tower_loads_read_none(path):
    """The goldens (regenerated before tower loads existed) and a file of the former writer."""
    rec = open_recording(path)
    assert rec.complete and rec.tower_load_N is None and rec.info.static_tower_load_N == ()
    frames = list(rec.frames())
    assert len(frames) == len(rec.scalars) > 30 and all(f.tower_load_N is None for f in frames)


def test_a_replays_csv_carries_the_runs_tower_columns(wind_recording, tmp_path, capsys):
    path, _, frames = wind_recording
    out = tmp_path / "replay.csv"
    assert main(["replay", str(path), "--speed", "max", "--csv", str(out)]) == 0
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    k = rows[0].index("tower_1_vertical_N")
    assert rows[0][-1] == "tower_3_transverse_N"
    got = np.array([[float(x) for x in r[k:]] for r in rows[1:]])
    np.testing.assert_allclose(got, np.stack([f.tower_load_N for f in frames]).reshape(len(frames), -1), rtol=1e-8)
