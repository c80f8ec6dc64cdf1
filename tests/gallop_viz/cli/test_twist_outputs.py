"""A [torsion] run end to end (issue 21): `gallop run` of the thesis line with GJ 159 N m^2, I 2e-4 kg m and a 1 deg
start in twist writes twist_max_deg and twist_mid_deg in the CSV, fields 23-24 in the recording (CSV = recording =
the solver's frames), a summary `twist` line whose largest |twist| is the CSV's and whose dominant frequency is the
first torsional mode's (k / 2L) sqrt(GJ / I) within one FFT bin (docs/torsion.md section 7), and `gallop compare`
of the recording with itself passes on the twist."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from gallop_viz.cli.main import main
from gallop_viz.recording.reader import open_recording
from solver import simulate
from solver.model.statics import unstretched_length
from solver.scenario import load_scenario

GJ, INERTIA, T_END = 159.0, 2.0e-4, 8.0

TOML = f"""name = "thesis-twist"
description = "The thesis line with the conductor's twist: 1 deg of the first torsional mode at the start"

[line]
mass_kg_per_m = 1.0
g_m_per_s2 = 9.8
EA_N = 21560000.0
span_m = 320.0
sag_m = 9.0
n_spans = 2
string_length_m = 3.0
diameter_m = 0.0281

[initial]
factor = 1.0
perturb_twist_deg = 1.0

[numerics]
scheme = "upwind"
cells_per_span = 20

[run]
t_end_s = {T_END}
every_steps = 1

[torsion]
GJ_N_m2 = {GJ}
inertia_kg_m = {INERTIA}
"""


@pytest.fixture(scope="module")
def twist_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("twistcli")
    path = tmp / "thesis-twist.toml"
    path.write_text(TOML)
    return tmp, path


def test_csv_recording_summary_and_frames_agree(twist_run, capsys):
    tmp, path = twist_run
    out, rec_path = tmp / "run.csv", tmp / "run.mcap"
    assert main(["run", str(path), "--no-progress", "--csv", str(out), "--mcap", str(rec_path)]) == 0
    summary = capsys.readouterr().out
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t_s"]) for r in rows])
    twist = np.array([[float(r["twist_max_deg"]), float(r["twist_mid_deg"])] for r in rows])
    assert twist[0, 1] == pytest.approx(1.0, abs=1e-6)  # the start: 1 deg at mid-span (mode 1's antinode)
    assert np.all(twist[:, 0] >= np.abs(twist[:, 1]) - 1e-9)  # the largest of any point >= mid-span's
    rec = open_recording(rec_path)
    np.testing.assert_allclose(rec.twist_deg, twist, rtol=1e-8, atol=1e-9)  # the CSV's %.9g
    frames = list(simulate(load_scenario(str(path))).frames())
    np.testing.assert_array_equal(rec.twist_deg, np.stack([f.twist_deg for f in frames]))  # the solver's own
    [line] = [x for x in summary.splitlines() if x.startswith("twist ")]
    i = int(np.argmax(twist[:, 0]))
    assert f"largest {twist[i, 0]:.3f} deg at t = {t[i]:.3f} s" in line
    f_hz = float(line.split("dominant frequency ")[1].split(" Hz")[0])
    sc = load_scenario(str(path))
    f1 = math.sqrt(GJ / INERTIA) / (2.0 * unstretched_length(sc.line))  # 1.3911 Hz
    assert abs(f_hz - f1) < 1.0 / (t[-1] - t[0]), (f_hz, f1)
    assert main(["compare", str(rec_path), str(rec_path), "--no-plot", "--tol", "0"]) == 0
    assert "twist_mid_deg largest |twist| A" in capsys.readouterr().out


def test_rerun_file_holds_the_runs_twist_and_marker(twist_run, capsys):
    from gallop_viz.analysis.twist import mid_span_point, twist_marker
    from tests.gallop_viz.rerun.test_rerun_sink import read_columns

    tmp, path = twist_run
    rrd = tmp / "run.rrd"
    assert main(["run", str(path), "--no-progress", "--rrd", str(rrd), "--t-end", "2"]) == 0
    capsys.readouterr()
    frames = list(simulate(load_scenario(str(path)).with_overrides(t_end_s=2.0)).frames())
    cols = read_columns(rrd)
    assert [v[0] for v in cols["/twist/mid_deg"]["Scalars:scalars"]] == [f.twist_mid_deg for f in frames]
    assert [v[0] for v in cols["/twist/max_deg"]["Scalars:scalars"]] == [f.twist_max_deg for f in frames]
    cable, mid = np.stack([f.cable_xyz for f in frames]), np.array([f.twist_mid_deg for f in frames])
    got = np.array([s[0] for s in cols["/world/span_01/twist"]["LineStrips3D:strips"]], dtype=np.float32)
    np.testing.assert_array_equal(got, twist_marker(mid_span_point(cable), mid).astype(np.float32))
