"""A sweep row of a run with [torsion] carries max_twist_deg, the largest |twist| of the frames (issue 21)."""

import numpy as np

from gallop_viz.sweep.run import run_case
from solver import load_scenario, simulate
from solver.scenario.write import scenario_to_dict


def test_sweep_row_has_the_largest_twist_of_the_frames():
    sc = load_scenario("bundle-coupled").with_overrides(t_end_s=8.0, cells_per_span=12)
    frames = list(simulate(sc).frames())
    expected = max(abs(f.twist_max_deg) for f in frames)
    row = run_case(scenario_to_dict(sc), "bundle-coupled")
    assert row["status"] == "ok", row["error"]
    assert np.isclose(row["max_twist_deg"], expected, rtol=1e-12)
    assert row["max_twist_deg"] >= 1.0  # the start's 1 deg in span 1
    plain = run_case(scenario_to_dict(load_scenario("thesis-steady").with_overrides(t_end_s=0.5)), "plain")
    assert plain["status"] == "ok" and "max_twist_deg" not in plain
