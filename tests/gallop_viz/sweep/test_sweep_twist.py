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


def test_shipped_bundle_stability_sweep_holds_the_shipped_case(tmp_path):
    """sweeps/bundle-stability.toml: its grid point of the shipped scenario (10 m/s, ice 8 mm above the axes) is
    `gallop stability bundle-coupled`'s growth rate, and the eccentricity it sweeps matters (none: stable)."""
    from pathlib import Path

    from gallop_viz.sweep.run import run_sweep
    from gallop_viz.sweep.spec import load_spec
    from solver.model.stability import line_stability

    spec = load_spec(Path(__file__).parents[3] / "sweeps" / "bundle-stability.toml", output=tmp_path / "out")
    res = run_sweep(spec, workers=1, stability=True, plot=False)
    assert res.n_ok == len(res.cases) == 180
    rows = {tuple(c.values.values()): res.rows[c.case_id] for c in res.cases}
    shipped = rows[(10.0, 90.0, 0.008)]["max_growth_rate_1_s"]
    assert shipped == line_stability(load_scenario("bundle-coupled"), names="none").max_growth_rate > 0.0
    assert rows[(10.0, 90.0, 0.0)]["max_growth_rate_1_s"] < 0.0  # no eccentric ice: no coupling, no galloping
