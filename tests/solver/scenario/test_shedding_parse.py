"""[[ice_shedding]] entries (issue 20, part 5): parsed into Scenario.ice_shedding and each conductor's own events;
the shed mass is the fraction of the ice's (conductors.iced); the scenario writes back to TOML that parses to the
same; every bad value gets one line naming the entry and its key."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from solver import InputError
from solver.model import conductors as table
from solver.scenario import parse_scenario, scenario_to_toml
from solver.scenario.schema import IceShedding
from solver.scenario.shedding_list import ice_mass_kg_per_m, mass_ratios

BASE = """
name = "base"
[line]
conductor = "hawk"
ice_thickness_m = 0.0127
ice_density_kg_m3 = 917.0
span_m = 300.0
sag_m = 8.0
n_spans = 3
[initial]
factor = 1.0
[run]
t_end_s = 10.0
"""

TWO = """
[[conductor]]
name = "A"
attach_z_m = 5.0
[[conductor]]
name = "B"
ice_thickness_m = 0.02
"""


def _parse(text: str):
    if text.startswith("ice_shedding ="):  # a top-level key goes before the tables
        return parse_scenario(tomllib.loads(text + BASE), "base")
    return parse_scenario(tomllib.loads(BASE + text), "base")


def test_one_conductor_events_and_the_shed_mass():
    sc = _parse("[[ice_shedding]]\nspans = [1, 3]\nt_s = 2.0\nfraction = 0.5\n")
    assert sc.ice_shedding == (IceShedding("", (1, 3), 2.0, 0.5),)
    hawk = table.get("hawk")
    ice = 917.0 * np.pi * 0.0127 * (hawk.diameter_m + 0.0127)  # radial ice on the bare diameter, by hand
    assert ice_mass_kg_per_m(sc) == pytest.approx(ice, rel=1e-12)
    rho = mass_ratios(sc, sc.ice_shedding)
    assert rho == pytest.approx([1.0 - 0.5 * ice / sc.line.m, 1.0, 1.0 - 0.5 * ice / sc.line.m], rel=1e-12)
    # half the ice shed twice is all of it: the bare conductor's mass
    twice = mass_ratios(sc, sc.ice_shedding * 2)
    assert twice[0] * sc.line.m == pytest.approx(hawk.mass_kg_per_m, rel=1e-12)


def test_each_conductor_gets_its_own_events_and_sections_their_spans():
    sc = _parse(
        TWO + '[[ice_shedding]]\nconductor = "B"\nspans = [2, 3]\nt_s = 1.0\nfraction = 1.0\n'
        '[[ice_shedding]]\nconductor = "A"\nspans = [1]\nt_s = 3.0\nfraction = 0.25\n'
    )
    a, b = (c.scenario for c in sc.conductors)
    assert a.ice_shedding == (IceShedding("A", (1,), 3.0, 0.25),)
    assert b.ice_shedding == (IceShedding("B", (2, 3), 1.0, 1.0),)
    # B's own ice (20 mm) is what it sheds
    assert ice_mass_kg_per_m(b) > ice_mass_kg_per_m(a)
    assert mass_ratios(b, b.ice_shedding)[1] * b.line.m == pytest.approx(table.get("hawk").mass_kg_per_m)


def test_section_scenarios_take_their_own_spans():
    text = BASE.replace("span_m = 300.0\nsag_m = 8.0\nn_spans = 3\n", "")
    text = text.replace("[initial]", "[[line.section]]\nspans_m = [300.0, 320.0]\nsag_m = 8.0\n"
                        "[[line.section]]\nspans_m = [280.0, 300.0]\nsag_m = 8.0\n[initial]")  # fmt: skip
    sc = parse_scenario(tomllib.loads(text + "[[ice_shedding]]\nspans = [2, 3]\nt_s = 1.0\nfraction = 0.5\n"), "x")
    assert sc.section_scenario(0).ice_shedding == (IceShedding("", (2,), 1.0, 0.5),)
    assert sc.section_scenario(1).ice_shedding == (IceShedding("", (1,), 1.0, 0.5),)


@pytest.mark.parametrize("two", [False, True])
def test_round_trip(two):
    extra = TWO if two else ""
    who = 'conductor = "B"\n' if two else ""
    sc = _parse(extra + f"[[ice_shedding]]\n{who}spans = [2]\nt_s = 0.0\nfraction = 0.3\n"
                f"[[ice_shedding]]\n{who}spans = [1, 2]\nt_s = 4.5\nfraction = 0.7\n")  # fmt: skip
    back = parse_scenario(tomllib.loads(scenario_to_toml(sc)), sc.name, sc.source)
    assert back == sc and len(back.ice_shedding) == 2


@pytest.mark.parametrize(
    "entry, words",
    [
        ("spans = [1]\nt_s = 1.0\nfraction = 0.5\nwhen = 2", "unknown key 'when' in ice_shedding[1]"),
        ("spans = [4]\nt_s = 1.0\nfraction = 0.5", "ice_shedding[1].spans"),
        ("spans = []\nt_s = 1.0\nfraction = 0.5", "ice_shedding[1].spans"),
        ("spans = [1, 1]\nt_s = 1.0\nfraction = 0.5", "ice_shedding[1].spans"),
        ("spans = 1\nt_s = 1.0\nfraction = 0.5", "ice_shedding[1].spans"),
        ("spans = [1]\nt_s = 10.0\nfraction = 0.5", "ice_shedding[1].t_s"),
        ("spans = [1]\nt_s = -1.0\nfraction = 0.5", "ice_shedding[1].t_s"),
        ("spans = [1]\nfraction = 0.5", "ice_shedding[1].t_s"),
        ("spans = [1]\nt_s = 1.0\nfraction = 0.0", "ice_shedding[1].fraction"),
        ("spans = [1]\nt_s = 1.0\nfraction = 1.5", "ice_shedding[1].fraction"),
        ("spans = [1]\nt_s = 1.0\nfraction = true", "ice_shedding[1].fraction"),
        ('conductor = "A"\nspans = [1]\nt_s = 1.0\nfraction = 0.5', "ice_shedding[1].conductor"),
    ],
)
def test_bad_entries_one_line(entry, words):
    with pytest.raises(InputError) as e:
        _parse(f"[[ice_shedding]]\n{entry}\n")
    assert words in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize(
    "text, words",
    [
        (TWO + '[[ice_shedding]]\nconductor = "C"\nspans = [1]\nt_s = 1.0\nfraction = 0.5\n', "conductor must name"),
        (TWO + "[[ice_shedding]]\nspans = [1]\nt_s = 1.0\nfraction = 0.5\n", "conductor must name"),
        ("[[ice_shedding]]\nspans = [1]\nt_s = 1.0\nfraction = 0.6\n" * 2, "span 1 would shed 1.2"),
        ("ice_shedding = 3\n", "[[ice_shedding]] must be"),
    ],
)
def test_bad_lines_one_line(text, words):
    with pytest.raises(InputError) as e:
        _parse(text)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_a_conductor_without_ice_has_nothing_to_shed():
    text = BASE.replace("ice_thickness_m = 0.0127\n", "")
    with pytest.raises(InputError, match=r"ice_shedding\[1\]: the line carries no ice") as e:
        parse_scenario(tomllib.loads(text + "[[ice_shedding]]\nspans = [1]\nt_s = 1.0\nfraction = 0.5\n"), "x")
    assert "\n" not in str(e.value)
    two = TWO.replace("ice_thickness_m = 0.02", "ice_thickness_m = 0.0")
    with pytest.raises(InputError, match=r"ice_shedding\[1\]: conductor B carries no ice"):
        _parse(two + '[[ice_shedding]]\nconductor = "B"\nspans = [1]\nt_s = 1.0\nfraction = 0.5\n')


def test_a_run_shortened_before_a_shedding_drops_it_and_round_trips():
    sc = _parse(TWO + '[[ice_shedding]]\nconductor = "B"\nspans = [1]\nt_s = 4.0\nfraction = 0.5\n'
                '[[ice_shedding]]\nconductor = "A"\nspans = [2]\nt_s = 1.0\nfraction = 0.5\n')  # fmt: skip
    short = sc.with_overrides(t_end_s=2.0)
    assert [e.t_s for e in short.ice_shedding] == [1.0]
    assert short.conductors[1].scenario.ice_shedding == () and len(short.conductors[0].scenario.ice_shedding) == 1
    assert parse_scenario(tomllib.loads(scenario_to_toml(short)), sc.name, sc.source) == short
    assert sc.with_overrides(cfl=0.5).ice_shedding == sc.ice_shedding


def test_the_command_line_says_it_in_one_line_and_exits_2(tmp_path, capsys):
    from gallop_viz.cli.main import main
    from tests.solver.scenario.test_bad_input import assert_one_line_error

    path = tmp_path / "bad.toml"
    path.write_text(BASE + "[[ice_shedding]]\nspans = [9]\nt_s = 1.0\nfraction = 0.5\n")
    code = main(["run", str(path), "--no-progress"])
    assert code == 2
    assert_one_line_error(code, capsys.readouterr().err, "ice_shedding[1].spans", "1..3")


def test_no_shedding_where_a_spacer_holds_the_span():
    text = TWO + '[[spacer]]\nbetween = ["A", "B"]\nspan = 2\nposition_m = 100.0\n'
    ok = _parse(text + '[[ice_shedding]]\nconductor = "B"\nspans = [1]\nt_s = 1.0\nfraction = 0.5\n')
    assert len(ok.ice_shedding) == 1
    with pytest.raises(InputError, match=r"ice_shedding\[1\]: span 2 of B carries a spacer") as e:
        _parse(text + '[[ice_shedding]]\nconductor = "B"\nspans = [2]\nt_s = 1.0\nfraction = 0.5\n')
    assert "\n" not in str(e.value)
