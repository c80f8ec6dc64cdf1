"""The twist in the CSV and the MCAP recording (issue 21): columns twist_max_deg, twist_mid_deg (last) and fields
23-24 of the scalars message (proto3 optional: a twist of 0 is told from none), read back as Recording.twist_deg
and Frame.twist_deg, so a replay's batches carry it: CSV = recording = frames. A run without twist has neither;
older files (the goldens, a file of the former writer) read None; a reader of the former schema skips the fields.
Synthetic twist on a real run's frames (`with_twist`) until the solver gives its own."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from gallop_viz.cli.main import main
from gallop_viz.recording import format as fmt
from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import TWIST_COLUMNS, CsvSink, run_batches_to_sinks
from solver import load_scenario, simulate
from solver.run.batch import FrameBatch, batched
from tests.gallop_viz.analysis.test_twist_summary import with_twist

GOLDEN = Path(__file__).resolve().parents[3] / "recordings" / "golden"
DATA = Path(__file__).resolve().parent / "data"


def _rows(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


@pytest.fixture(scope="module")
def twisted(tmp_path_factory):
    """thesis-asym (2 spans) for 2 s with a synthetic twist, into a CSV and a recording; the first frame's twist 0."""
    tmp = tmp_path_factory.mktemp("twist")
    sc = load_scenario("thesis-asym").with_overrides(t_end_s=2.0, cells_per_span=20)
    sim = simulate(sc)
    info, kept = replace(sim.info(), twist=True), []  # the synthetic twist's run, flagged as a [torsion] run's
    sinks = [CsvSink(tmp / "run.csv"), McapSink(tmp / "run.mcap", scenario=sc, geometry_every=1)]
    for b in run_batches_to_sinks(info, with_twist(sim.batches(size=16)), sinks, sim.stats):
        kept.append(b)
    twist = np.concatenate([b.twist_deg for b in kept])
    assert twist[0, 1] == 0.0 and np.abs(twist[:, 1]).max() > 2.0  # sin(0): a twist of exactly 0 to tell from none
    return tmp, sc, twist, np.concatenate([b.t_s for b in kept])


def test_csv_recording_and_frames_agree(twisted):
    tmp, _, twist, t = twisted
    head, rows = _rows(tmp / "run.csv")
    assert head[-2:] == list(TWIST_COLUMNS) and head.count("twist_max_deg") == 1
    np.testing.assert_allclose(rows[:, -2:], twist, rtol=1e-8, atol=1e-12)  # %.9g
    np.testing.assert_allclose(rows[:, 0], t, rtol=1e-8)
    rec = open_recording(tmp / "run.mcap")
    np.testing.assert_array_equal(rec.twist_deg, twist)  # doubles: exact
    np.testing.assert_array_equal(rec.twist_max_deg, twist[:, 0])
    np.testing.assert_array_equal(rec.twist_mid_deg, twist[:, 1])
    back = list(rec.frames())
    np.testing.assert_array_equal(np.stack([f.twist_deg for f in back]), twist)
    replayed = np.concatenate([b.twist_deg for b in batched(iter(back), size=7)])  # a replay's batches
    np.testing.assert_array_equal(replayed, twist)
    assert back[0].twist_mid_deg == 0.0  # present, not absent


def test_a_replays_csv_carries_the_twist_columns(twisted, capsys):
    tmp, _, twist, _ = twisted
    out = tmp / "replay.csv"
    assert main(["replay", str(tmp / "run.mcap"), "--speed", "max", "--csv", str(out)]) == 0
    head, rows = _rows(out)
    assert head == _rows(tmp / "run.csv")[0]
    np.testing.assert_allclose(rows[:, -2:], twist, rtol=1e-8, atol=1e-12)


def test_a_run_without_twist_has_no_twist_columns_nor_fields(tmp_path):
    sc = load_scenario("thesis-asym").with_overrides(t_end_s=0.5, cells_per_span=20)
    sim = simulate(sc)
    sinks = [CsvSink(tmp_path / "a.csv"), McapSink(tmp_path / "a.mcap", scenario=sc)]
    for _ in run_batches_to_sinks(sim.info(), sim.batches(), sinks, sim.stats):
        pass
    head, _ = _rows(tmp_path / "a.csv")
    assert head[-1] != "twist_mid_deg" and "twist_max_deg" not in head
    rec = open_recording(tmp_path / "a.mcap")
    assert rec.twist_deg is None and rec.twist_mid_deg is None
    assert all(f.twist_deg is None for f in rec.frames())


def test_csv_header_is_whole_in_begin_with_the_twist_columns_of_a_torsion_run(tmp_path):
    sim = simulate(load_scenario("thesis-asym").with_overrides(t_end_s=0.5, cells_per_span=20))
    for twist in (False, True):
        sink = CsvSink(tmp_path / "none.csv")
        sink.begin(replace(sim.info(), twist=twist))
        begun = (tmp_path / "none.csv").read_text()  # flushed in begin: a run without frames keeps one line
        assert begun.startswith("t_s,t_star,") and begun.count("\n") == 1 and begun.endswith("\n")
        assert begun.rstrip("\n").endswith(",twist_max_deg,twist_mid_deg") == twist
        sink.end(None)
        assert (tmp_path / "none.csv").read_text() == begun


def test_batches_with_and_without_twist_after_a_twisted_start_write_nan(tmp_path):
    """A CSV whose run started with twist keeps the columns: a later batch without it writes nan there."""
    sim = simulate(load_scenario("thesis-asym").with_overrides(t_end_s=0.5, cells_per_span=20))
    batches = list(sim.batches(size=8))
    first = next(with_twist(batches[:1]))
    sink = CsvSink(tmp_path / "mix.csv")
    sink.begin(replace(sim.info(), twist=True))
    sink.write_batch(first)
    sink.write_batch(FrameBatch.of_frames(list(batches[1].frames())))
    sink.end(None)
    head, rows = _rows(tmp_path / "mix.csv")
    assert head[-2:] == list(TWIST_COLUMNS)
    np.testing.assert_allclose(rows[: len(first), -2:], first.twist_deg, rtol=1e-8, atol=1e-12)
    assert np.isnan(rows[len(first) :, -2:]).all()


@pytest.mark.parametrize("path", [*sorted(GOLDEN.glob("*.mcap")), DATA / "ref-format2.mcap"], ids=lambda p: p.stem)
def test_recordings_before_the_twist_read_none(path):
    rec = open_recording(path)
    assert rec.complete and rec.twist_deg is None and rec.twist_max_deg is None
    assert all(f.twist_deg is None for f in rec.frames())


def test_a_reader_of_the_former_schema_skips_the_twist_fields(twisted):
    """A message with the twist decoded by the class of ref-format2.mcap's own schema (before fields 23-24):
    the same numbers, no twist."""
    tmp = twisted[0]
    with open(DATA / "ref-format2.mcap", "rb") as fh:
        old = next(s for s in make_reader(fh).get_summary().schemas.values() if s.name == fmt.SCALARS_SCHEMA_NAME)
    assert "twist_max_deg" not in mcap_scalars.message_class(old.name, old.data).DESCRIPTOR.fields_by_name
    with open(tmp / "run.mcap", "rb") as fh:
        msgs = [m.data for _, _, m in make_reader(fh).iter_messages(topics=[fmt.TOPIC_SCALARS])]
    new_cls = mcap_scalars.scalars_class(fmt.SCALARS_SCHEMA_NAME)
    old_cls = mcap_scalars.message_class(old.name, old.data)
    for data in msgs[:5]:
        new, was = mcap_scalars.to_dict(new_cls.FromString(data)), mcap_scalars.to_dict(old_cls.FromString(data))
        assert set(new) - set(was) >= set(mcap_scalars.TWIST) and not set(mcap_scalars.TWIST) & set(was)
        assert all(was[k] == new[k] for k in was)
