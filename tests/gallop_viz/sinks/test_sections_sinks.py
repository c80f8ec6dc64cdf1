"""A line of several tension sections through the CLI, CSV, MCAP (and replay) and Rerun."""

import csv
import subprocess
import sys

import numpy as np
import pytest

from gallop_viz.recording.reader import open_recording
from tests.solver.run.test_sections import TWO_SECTIONS


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("sections")
    sc = d / "two.toml"
    sc.write_text(TWO_SECTIONS)
    # MCAP geometry at every frame (not the display cadence): the replay's CSV is then the run's
    cmd = [sys.executable, "-m", "gallop_viz.cli.main", "run", str(sc), "--no-progress",
           "--csv", str(d / "a.csv"), "--mcap", str(d / "a.mcap"), "--rrd", str(d / "a.rrd"),
           "--mcap-geometry-every", "1"]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return d, run.stdout


def _csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_summary_names_every_section(outputs):
    _, out = outputs
    assert "section 1    spans 1-3 (320, 250, 400 m, ruling 340.4 m): static 15806.7 N" in out
    assert "section 2    spans 4-5 (300, 300 m, ruling 300.0 m): static 12000.0 N" in out


def test_csv_mcap_and_replay_carry_each_sections_tension(outputs):
    d, _ = outputs
    head, rows = _csv(d / "a.csv")
    k1, k2, kt = head.index("section_1_tension_N"), head.index("section_2_tension_N"), head.index("tension_N")
    np.testing.assert_array_equal(rows[:, kt], np.maximum(rows[:, k1], rows[:, k2]))
    assert np.ptp(rows[:, k2]) > 1000.0  # the sections move
    rec = open_recording(d / "a.mcap")
    assert [s.n_spans for s in rec.info.sections] == [3, 2]
    assert list(rec.info.geometry.strain_towers) == [True, False, False, True, False, True]
    frames = list(rec.frames())
    per = np.array([f.section_tension_N for f in frames])
    np.testing.assert_allclose(per, rows[:, [k1, k2]], rtol=1e-8)
    assert frames[-1].cable_xyz.shape[0] == 5 and frames[-1].string_pivot_xyz.shape == (3, 3)
    run = subprocess.run([sys.executable, "-m", "gallop_viz.cli.main", "replay", str(d / "a.mcap"), "--speed", "max",
                          "--csv", str(d / "b.csv")], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stderr
    head_b, rows_b = _csv(d / "b.csv")
    assert head_b == head
    np.testing.assert_allclose(rows_b, rows, rtol=1e-8, atol=1e-9)


def test_rerun_logs_a_series_per_section(outputs):
    from rerun.chunk import RrdReader

    d, _ = outputs
    chunks = RrdReader(str(d / "a.rrd")).stream().to_chunks()
    paths = {c.entity_path.lstrip("/") for c in chunks}
    assert {"tension/section_1", "tension/section_2", "tension/horizontal"} <= paths
    values = []
    for c in chunks:
        if c.entity_path.lstrip("/") == "tension/section_2" and not c.is_static:
            rb = c.to_record_batch()
            values += [v[0] for v in rb.column(rb.schema.names.index("Scalars:scalars")).to_pylist() if v]
    _, rows = _csv(d / "a.csv")
    assert len(values) == len(rows)


def test_a_sweep_case_reports_each_sections_peak():
    import tomllib

    from gallop_viz.sweep.run import run_case
    from gallop_viz.sweep.spec import case_document

    base = tomllib.loads(TWO_SECTIONS)
    # at 10 kN section 2 is released slack: ader3 is refused there (tests/solver/run/test_slack_energy.py)
    cases = [{"line.section[2].tension_N": h, "numerics.scheme": "ader3-eno"} for h in (10000.0, 14000.0)]
    rows = [run_case(case_document(base, case), "two") for case in cases]
    assert all(r["status"] == "ok" for r in rows), rows
    for r, h in zip(rows, (10000.0, 14000.0), strict=True):
        assert r["section_2_peak_tension_N"] > h  # released at 0.9 x its static shape: it tightens
        assert r["peak_tension_N"] == pytest.approx(max(r["section_1_peak_tension_N"], r["section_2_peak_tension_N"]))
    # sections are independent; the line's step is the smallest of its sections' (section 2 released slack at
    # 10 kN cuts it), so section 1 runs at another step in the two cases: the same to the scheme's step error
    assert rows[0]["section_1_peak_tension_N"] == pytest.approx(rows[1]["section_1_peak_tension_N"], rel=5e-3)
    assert rows[1]["section_2_peak_tension_N"] > rows[0]["section_2_peak_tension_N"]
