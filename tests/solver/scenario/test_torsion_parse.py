"""[torsion], [line] bundle and [[pendulum]] (issue 21): what they parse to, write-back, and bad input in one line."""

import tomllib

import pytest

from solver.errors import InputError
from solver.scenario import parse_scenario, scenario_to_toml


def base(**extra):
    d = {
        "line": {"n_spans": 2, "conductor": "drake", "span_m": 320.0, "sag_m": 9.0, "ice_thickness_m": 0.0127},
        "numerics": {"scheme": "ader3", "cells_per_span": 20, "cfl": 0.9},
        "run": {"t_end_s": 10.0},
        "torsion": {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4, "ice_eccentricity_m": 0.005, "damping_ratio": 0.01},
    }
    for k, v in extra.items():
        d[k] = d[k] | v if isinstance(v, dict) and k in d else v
    return d


def test_bundle_is_n_subconductors_with_the_same_sag():
    one = parse_scenario(base(), "one")
    four = parse_scenario(base(line={"bundle": {"subconductors": 4, "spacing_m": 0.45}}), "four")
    assert four.line.m == pytest.approx(4.0 * one.line.m, rel=1e-12)
    assert four.line.EA == pytest.approx(4.0 * one.line.EA, rel=1e-12)
    assert four.line.sag == one.line.sag
    assert four.bundle.radius_m == pytest.approx(0.45 / 2**0.5, rel=1e-12)  # a square's half diagonal


def test_tension_of_a_bundle_is_per_subconductor():
    doc = base(line={"bundle": {"subconductors": 2, "spacing_m": 0.4}, "tension_N": 30e3})
    del doc["line"]["sag_m"]
    two = parse_scenario(doc, "two")
    del doc["line"]["bundle"]
    one = parse_scenario(doc, "one")
    assert two.line.sag == pytest.approx(one.line.sag, rel=1e-12)


def test_typical_GJ_and_inertia_of_the_conductor_table():
    doc = base()
    doc["torsion"] = {"damping_ratio": 0.01}
    t = parse_scenario(doc, "typical").torsion
    assert t.GJ_N_m2 == 159.0  # Drake's, the value galloping studies use
    assert t.inertia_kg_m == pytest.approx(1.628 * 0.02814**2 / 8.0, rel=1e-3)  # solid cylinder m d^2 / 8


def test_write_back_parses_to_the_same_scenario():
    doc = base(line={"bundle": {"subconductors": 4, "spacing_m": 0.45}}, initial={"perturb_twist_deg": 2.0})
    doc["pendulum"] = [{"span": 2, "position_m": 100.0, "mass_kg": 12.0, "arm_m": 0.4}]
    sc = parse_scenario(doc, "round")
    assert parse_scenario(tomllib.loads(scenario_to_toml(sc)), "round") == sc


def test_pendulums_go_to_their_conductor_and_section():
    doc = base()
    doc["conductor"] = [{"name": "A", "attach_z_m": 0.0}, {"name": "B", "attach_z_m": 5.0}]
    doc["pendulum"] = [{"conductor": "B", "span": 2, "position_m": 160.0, "mass_kg": 10.0, "arm_m": 0.3}]
    sc = parse_scenario(doc, "two")
    a, b = sc.conductor_scenarios
    assert a.pendulums == () and len(b.pendulums) == 1
    assert b.section_scenario(0).pendulums[0].span == 2


BAD = [
    ({"torsion": {"GJ_N_m2": -1.0, "inertia_kg_m": 2e-4}}, "torsion.GJ_N_m2"),
    ({"torsion": {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4, "stiff": 1}}, "unknown key 'stiff'"),
    ({"torsion": {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4, "damping_ratio": 1.5}}, "damping_ratio"),
    ({"torsion": {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4, "ice_eccentricity_m": 0.05}}, "at most"),
    ({"torsion": {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4, "modes": 40}}, "torsion.modes"),
    ({"torsion": "yes"}, "[torsion] must be a table"),
    ({"line": {"bundle": {"subconductors": 1, "spacing_m": 0.4}}}, "subconductors"),
    ({"line": {"bundle": {"subconductors": 4}}}, "spacing_m"),
    ({"line": {"bundle": {"subconductors": 4, "spacing_m": 3.0}}}, "at most 2 m"),
    ({"pendulum": [{"span": 3, "position_m": 10.0, "mass_kg": 1.0, "arm_m": 0.3}]}, "pendulum[1].span"),
    ({"pendulum": [{"span": 1, "position_m": 400.0, "mass_kg": 1.0, "arm_m": 0.3}]}, "inside span 1"),
    ({"pendulum": [{"span": 1, "position_m": 10.0, "mass_kg": 1.0}]}, "mass_kg and arm_m"),
    ({"pendulum": [{"span": 1, "position_m": 10.0, "mass_kg": 1.0, "arm_m": 0.3, "conductor": "A"}]}, "one conductor"),
    ({"initial": {"perturb_twist_deg": 45.0}}, "at most 30 deg"),
    ({"ice_shedding": [{"spans": [1], "t_s": 1.0, "fraction": 0.5}]}, "[[ice_shedding]] with [torsion]"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_input_is_one_line_naming_the_key(extra, message):
    with pytest.raises(InputError) as err:
        parse_scenario(base(**extra), "bad")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_twist_keys_without_torsion_are_refused():
    doc = base(initial={"perturb_twist_deg": 1.0})
    del doc["torsion"]
    with pytest.raises(InputError, match="needs a \\[torsion\\] table"):
        parse_scenario(doc, "bad")
    doc = base()
    del doc["torsion"]
    doc["pendulum"] = [{"span": 1, "position_m": 10.0, "mass_kg": 1.0, "arm_m": 0.3}]
    with pytest.raises(InputError, match="\\[\\[pendulum\\]\\] needs a \\[torsion\\]"):
        parse_scenario(doc, "bad")
    doc = base()
    doc["torsion"] = {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4, "ice_eccentricity_m": 0.005}
    doc["line"]["ice_thickness_m"] = 0.0
    with pytest.raises(InputError, match="needs ice"):
        parse_scenario(doc, "bad")
