"""The conductor table and ice (solver/conductors.py) as a scenario uses them."""

import math

import pytest

from solver.errors import InputError
from solver.model import conductors
from solver.scenario import parse_scenario


def line_doc(**line):
    return {"line": line, "run": {"t_end_s": 1.0}}


def test_table_values_are_physical():
    for c in conductors.table().values():
        assert 0.005 < c.diameter_m < 0.06 and 0.2 < c.mass_kg_per_m < 4.0
        # aluminium/steel composite: density between aluminium (2700) and steel (7850) kg/m^3
        density = c.mass_kg_per_m / (math.pi * c.diameter_m**2 / 4)
        assert 1500 < density < 4000
        # rated strength of 80..400 MPa on the full circle is what ACSR gives
        assert 80e6 < c.rated_strength_N / (math.pi * c.diameter_m**2 / 4) < 400e6


def test_conductor_fills_the_line_and_explicit_keys_win():
    sc = parse_scenario(line_doc(conductor="Drake"), "c")
    drake = conductors.get("drake")
    assert sc.line.m == drake.mass_kg_per_m and sc.line.EA == drake.EA_N
    assert sc.section.diameter_m == drake.diameter_m and sc.section.rated_strength_N == drake.rated_strength_N
    sc = parse_scenario(line_doc(conductor="drake", EA_N=3.0e7, diameter_m=0.03), "c")
    assert sc.line.EA == 3.0e7 and sc.section.diameter_m == 0.03 and sc.line.m == drake.mass_kg_per_m


def test_ice_adds_diameter_and_mass():
    sc = parse_scenario(line_doc(conductor="drake", ice_thickness_m=0.01), "c")
    d = conductors.get("drake").diameter_m
    assert sc.section.iced_diameter_m == pytest.approx(d + 0.02)
    ice = 900.0 * math.pi / 4 * ((d + 0.02) ** 2 - d**2)  # annulus area times density
    assert sc.line.m == pytest.approx(conductors.get("drake").mass_kg_per_m + ice)


@pytest.mark.parametrize(
    "line, message",
    [
        ({"conductor": "nope"}, "unknown conductor 'nope'"),
        ({"conductor": 3}, "line.conductor must be a string"),
        ({"ice_thickness_m": 0.01}, "needs the bare diameter"),
        ({"diameter_m": -1.0}, "line.diameter_m must be a finite number > 0"),
        ({"diameter_m": 0.03, "ice_thickness_m": -0.01}, "ice_thickness_m must be >= 0"),
    ],
)
def test_bad_conductor_input(line, message):
    with pytest.raises(InputError, match=message) as exc:
        parse_scenario(line_doc(**line), "c")
    assert "\n" not in str(exc.value)
