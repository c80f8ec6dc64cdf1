"""[[conductor]] entries (issue 20, part 1): each conductor is the line's document with its own keys; the
scenario writes back to TOML that parses to the same; bad entries get one line naming the conductor and key."""

from __future__ import annotations

import tomllib

import pytest

from solver import InputError, load_scenario
from solver.model import conductors as table
from solver.scenario import parse_scenario, scenario_to_toml

BASE = """
name = "base"
[line]
conductor = "drake"
span_m = 300.0
sag_m = 8.0
n_spans = 3
string_length_m = 3.0
[initial]
perturb_z_m = 0.1
[run]
t_end_s = 1.0
[wind]
speed_m_s = 8.0
alpha0_deg = 30.0
"""


def _parse(extra: str):
    head = extra if extra.startswith("conductor =") else ""  # a top-level key before the tables
    return parse_scenario(tomllib.loads(head + BASE + extra[len(head) :]), "base")


def test_each_conductor_takes_the_lines_keys_and_its_own():
    sc = _parse(
        '[[conductor]]\nname = "A"\nattach_y_m = -5.0\n'
        '[[conductor]]\nname = "B"\nattach_z_m = 4.0\nconductor = "hawk"\nice_thickness_m = 0.01\nsag_m = 9.0\n'
        'perturb_z_m = -0.2\naero = "den-hartog-cubic"\n'
        '[[conductor]]\nname = "EW"\nattach_z_m = 8.0\nearth_wire = true\nmass_kg_per_m = 0.5\naero = "bare-circular"\n'
    )
    a, b, ew = (c.scenario for c in sc.conductors)
    drake, hawk = table.get("drake"), table.get("hawk")
    assert (a.line.m, a.line.sag, a.section.diameter_m) == (drake.mass_kg_per_m, 8.0, drake.diameter_m)
    assert a.wind.aero == sc.wind.aero
    assert a.initial[0].perturb_z_m == 0.1 and a.attachment_height_m == sc.attachment_height_m
    _, iced_m = table.iced(hawk.diameter_m, hawk.mass_kg_per_m, 0.01)
    assert b.line.m == pytest.approx(iced_m) and b.line.EA == hawk.EA_N and b.section.ice_thickness_m == 0.01
    assert (b.line.sag, b.initial[0].perturb_z_m) == (9.0, -0.2)
    assert (b.wind.aero, b.wind.alpha0_deg) == ("den-hartog-cubic", 30.0)
    assert b.attachment_height_m == sc.attachment_height_m + 4.0
    assert ew.line.m == 0.5 and ew.line.EA == drake.EA_N and sc.conductors[2].earth_wire
    assert all(c.scenario.line.span_lengths_m.tolist() == [300.0] * 3 for c in sc.conductors)


def test_a_tension_per_conductor_sets_its_sag():
    sc = _parse('[[conductor]]\nname = "A"\n[[conductor]]\nname = "B"\nattach_y_m = 5.0\ntension_N = 30000.0\n')
    a, b = (c.scenario for c in sc.conductors)
    assert a.line.sag == 8.0 and b.line.sag != 8.0
    assert b.line.sag == pytest.approx(table.get("drake").mass_kg_per_m * 9.80665 * 300.0**2 / (8 * 30000.0), rel=0.02)


@pytest.mark.parametrize("name", ["phase-horizontal", "phase-vertical"])
def test_the_shipped_phase_scenarios_write_back_to_the_same(name):
    sc = load_scenario(name)
    assert len(sc.conductors) >= 4 and any(c.earth_wire for c in sc.conductors)
    again = parse_scenario(tomllib.loads(scenario_to_toml(sc)), sc.name, sc.source)
    assert again == sc


def test_overrides_of_the_numerics_reach_every_conductor():
    sc = _parse('[[conductor]]\nname = "A"\n[[conductor]]\nname = "B"\nattach_y_m = 5.0\n')
    sc = sc.with_overrides(scheme="ader3", t_end_s=2.0)
    assert {c.scenario.numerics.scheme for c in sc.conductors} == {"ader3"}
    assert {c.scenario.output.t_end_s for c in sc.conductors} == {2.0}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('[[conductor]]\nname = "A"\nspan_m = 200.0\n', "unknown key 'span_m' in [[conductor]] 1"),
        ('[[conductor]]\nname = "A"\n[[conductor]]\nname = "A"\nattach_y_m = 3.0\n', "two conductors are named 'A'"),
        ('[[conductor]]\nname = "A"\n[[conductor]]\nname = "B"\n', "conductors A and B are attached at the same point"),
        ('[[conductor]]\nname = "A_1"\n', "conductor[1].name must be 1-16 letters"),
        ("[[conductor]]\nattach_y_m = 1.0\n", "conductor[1].name must be"),
        ('[[conductor]]\nname = "A"\nattach_z_m = -40.0\n', "conductor A: attach_z_m = -40 m puts its attachments"),
        ('[[conductor]]\nname = "A"\nattach_y_m = "left"\n', "conductor[1].attach_y_m must be a finite number"),
        ('[[conductor]]\nname = "A"\nearth_wire = 1\n', "conductor[1].earth_wire must be true or false"),
        ('[[conductor]]\nname = "A"\nsag_m = -3.0\n', "conductor A: "),
        ('[[conductor]]\nname = "A"\nconductor = "nope"\n', "conductor A: unknown conductor 'nope'"),
        ('[[conductor]]\nname = "A"\naero = "nope"\n', "conductor A: "),
        ('[[conductor]]\nname = "A"\nattach_z_m = -25.0\n', "conductor A: line.attachment_height_m = 5 m: the cable"),
        ("conductor = 3\n", "[[conductor]] must be one or more tables"),
    ],
)
def test_bad_entries_get_one_line_naming_them(extra, message):
    with pytest.raises(InputError) as err:
        _parse(extra)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_wind_keys_of_a_conductor_need_a_wind():
    text = BASE.replace("[wind]\nspeed_m_s = 8.0\nalpha0_deg = 30.0\n", "")
    with pytest.raises(InputError, match="needs a \\[wind\\] table"):
        parse_scenario(tomllib.loads(text + '[[conductor]]\nname = "A"\naero = "bare-circular"\n'), "x")
