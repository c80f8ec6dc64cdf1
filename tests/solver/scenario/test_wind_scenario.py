"""Scenarios with [wind], [damping], conductors and perturbations: parsing, round trip, bad input,
and the shipped galloping cases (short runs)."""

import tomllib

import numpy as np
import pytest

from gallop_viz.cli.main import main
from solver import Simulation, load_scenario
from solver.scenario import parse_scenario, scenario_to_toml

WINDY = """
name = "windy"
[line]
n_spans = 2
conductor = "hawk"
ice_thickness_m = 0.005
[initial]
perturb_z_m = 0.2
perturb_loops = 2
[numerics]
scheme = "ader3"
cells_per_span = 20
cfl = 0.9
[run]
t_end_s = 0.5
[wind]
speed_m_s = 12.0
alpha0_deg = 35.0
[damping]
ratio = 0.01
frequency_hz = 0.4
"""


def test_windy_scenario_round_trips_through_toml():
    sc = parse_scenario(tomllib.loads(WINDY), "windy")
    assert sc.wind.speed_m_s == 12.0 and sc.wind.air_density_kg_m3 == 1.225
    assert sc.section.conductor == "hawk" and sc.initial[0].kind == "equilibrium"
    back = parse_scenario(tomllib.loads(scenario_to_toml(sc)), "windy")
    assert back == sc


def test_run_info_describes_the_wind():
    sc = parse_scenario(tomllib.loads(WINDY), "windy")
    info = Simulation(sc).info()
    assert (info.wind_speed_m_s, info.conductor, info.aero_set) == (12.0, "hawk", "iced-crescent-illustrative")
    assert info.conductor_diameter_m == pytest.approx(0.02179 + 0.01)
    assert info.rated_strength_N == 86.7e3 and info.damping_ratio == 0.01


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("speed_m_s = 12.0", "speed_m_s = -1.0", ["wind.speed_m_s must be >= 0"]),
        ("speed_m_s = 12.0", "speed = 12.0", ["unknown key 'speed' in [wind]"]),
        ("alpha0_deg = 35.0", 'aero = "nope"', ["unknown aero set 'nope'"]),
        ("alpha0_deg = 35.0", "air_density_kg_m3 = 0.0", ["wind.air_density_kg_m3 must be a finite number > 0"]),
        ("ratio = 0.01", "ratio = 1.5", ["damping.ratio must be in [0, 1)"]),
        ("frequency_hz = 0.4", "", ["[damping] needs ratio and frequency_hz"]),
        ("frequency_hz = 0.4", "coefficient_N_s_per_m2 = 0.1", ["either ratio and frequency_hz"]),
        ('conductor = "hawk"', 'conductor = "hawkk"', ["unknown conductor 'hawkk'"]),
        ('conductor = "hawk"\nice_thickness_m = 0.005', "", ["[wind] needs the conductor diameter"]),
        ("perturb_loops = 2", "perturb_loops = 0", ["initial.perturb_loops must be an integer >= 1"]),
        ("perturb_z_m = 0.2", "perturb_z_m = 'a'", ["initial.perturb_z_m must be a number"]),
        ('scheme = "ader3"', 'scheme = "modal"', ["scheme modal does not carry wind"]),
    ],
)
def test_bad_wind_input_gives_one_line_errors(tmp_path, capsys, old, new, words):
    assert old in WINDY
    path = tmp_path / "bad.toml"
    path.write_text(WINDY.replace(old, new))
    code = main(["run", str(path), "--no-progress"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code != 0 and len(lines) == 1 and lines[0].startswith("gallop: error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])


def quarter_span_swing(name: str, t_end: float) -> tuple[float, float]:
    """Vertical peak-to-peak at span 1's quarter point over the first and the last tenth of a short run."""
    sc = load_scenario(name).with_overrides(t_end_s=t_end, cells_per_span=20)
    t, z = [], []
    for f in Simulation(sc).frames():
        t.append(f.t_s)
        z.append(f.cable_xyz[0, 5, 2])
    t, z = np.array(t), np.array(z)
    first, last = t < 0.1 * t_end, t > 0.9 * t_end
    return float(np.ptp(z[first])), float(np.ptp(z[last]))


def test_shipped_galloping_case_grows():
    start, end = quarter_span_swing("gallop-thesis-10ms", 60.0)
    assert end > 5.0 * start and end > 1.0  # metres


def test_shipped_subcritical_case_decays():
    start, end = quarter_span_swing("gallop-thesis-subcritical", 60.0)
    assert end < 0.6 * start
