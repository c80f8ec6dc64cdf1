"""Ground clearance (issue 20, part 2, for one conductor): [line] attachment_height_m puts the ground that far
below the attachment points; every frame's lowest point above it is the CSV's ground_clearance_min_m, and the
summary's `ground` line gives the run's lowest, when and where, beside the line at rest (height - deepest sag)."""

from __future__ import annotations

import csv

import pytest

from gallop_viz.cli.main import main
from solver import Simulation, load_scenario
from solver.scenario import parse_scenario
from solver.scenario.write import scenario_to_dict, scenario_to_toml
from tests.solver.scenario.test_bad_input import GOOD, assert_one_line_error, write


def _csv(path):
    return [float(r["ground_clearance_min_m"]) for r in csv.DictReader(open(path))]


def test_the_line_at_rest_clears_the_ground_by_height_minus_sag(tmp_path, capsys):
    out = tmp_path / "a.csv"
    assert main(["run", "thesis-steady", "--t-end", "2", "--no-progress", "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ground       lowest point 21.000 m above the ground" in text and "at rest 21.000 m" in text
    assert all(x == pytest.approx(21.0, abs=1e-6) for x in _csv(out))  # 30 m attachments - 9 m sag


def test_a_lower_line_and_a_release_below_rest(tmp_path, capsys):
    """thesis-15m (released with its lowest point 15 m down) on 20 m attachments: 5 m at the release."""
    d = scenario_to_dict(load_scenario("thesis-15m"))
    d["line"]["attachment_height_m"] = 20.0
    sc = parse_scenario(d, "low")
    assert sc.attachment_height_m == 20.0 and Simulation(sc).info().geometry.ground_z == -20.0
    assert parse_scenario(scenario_to_dict(sc), "again") == sc  # the writer keeps it
    path = tmp_path / "low.toml"
    path.write_text(scenario_to_toml(sc))
    out = tmp_path / "low.csv"
    assert main(["run", str(path), "--t-end", "3", "--no-progress", "--csv", str(out)]) == 0
    summary = capsys.readouterr().out
    clearance = _csv(out)
    assert clearance[0] == pytest.approx(5.0, abs=1e-6) and min(clearance) <= 5.0 + 1e-9
    assert f"lowest point {min(clearance):.3f} m above the ground" in summary and "attachments 20 m up" in summary


@pytest.mark.parametrize(
    "value, words",
    [
        ("5.0", ["attachment_height_m = 5 m", "would reach the ground", "9 m"]),
        ("-1.0", ["line.attachment_height_m must be a finite number > 0"]),
        ('"x"', ["line.attachment_height_m must be a number"]),
    ],
)
def test_bad_heights_are_refused(tmp_path, capsys, value, words):
    text = GOOD.replace("sag_m = 8.0", f"sag_m = 9.0\nattachment_height_m = {value}")
    code = main(["run", write(tmp_path, text), "--no-progress"])
    _, err = capsys.readouterr()
    assert code == 2
    assert_one_line_error(code, err, *words)


def test_mcap_scalars_and_sweeps_carry_it(tmp_path, capsys):
    """The recording's scalars hold each frame's clearance (field 19; the goldens, older, have none); a sweep
    case reports the run's lowest."""
    from pathlib import Path

    from gallop_viz.recording.reader import open_recording
    from gallop_viz.sweep.run import run_case

    rec_path, csv_path = tmp_path / "a.mcap", tmp_path / "a.csv"
    argv = ["run", "thesis-15m", "--t-end", "3", "--no-progress", "--mcap", str(rec_path), "--csv", str(csv_path)]
    assert main(argv) == 0
    capsys.readouterr()
    rec = open_recording(rec_path)
    assert rec.ground_clearance_min_m == pytest.approx(_csv(csv_path), rel=1e-5)  # the CSV has 6 digits
    golden = Path(__file__).resolve().parents[3] / "recordings" / "golden" / "thesis-steady.mcap"
    assert open_recording(golden).ground_clearance_min_m is None
    d = scenario_to_dict(load_scenario("thesis-15m").with_overrides(t_end_s=3.0))
    row = run_case(d, "case")
    assert row["status"] == "ok" and row["min_ground_clearance_m"] == pytest.approx(min(_csv(csv_path)), rel=1e-5)
