"""Several conductors on the same towers (issue 20, part 1): each is its own reduced model in the same wind, so a
conductor's rows of the line's frames are its run alone (with the same time step), moved to its attachment point;
the towers carry the sum of the conductors' loads; the static vertical load of an inner tower is the sum of
m g L over the conductors."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from solver import load_scenario, simulate
from solver.run.sections import LineSimulation
from solver.scenario import parse_scenario, scenario_to_toml

TWO = """
name = "two"
[line]
mass_kg_per_m = 1.0
EA_N = 2.156e7
span_m = 320.0
sag_m = 9.0
n_spans = 2
string_length_m = 3.0
diameter_m = 0.04
[initial]
perturb_z_m = 0.2
perturb_loops = 2
[numerics]
scheme = "ader2"
cells_per_span = 20
dt_s = 0.05
[run]
t_end_s = 4.0
every_steps = 4
[wind]
speed_m_s = 10.0
alpha0_deg = 40.0
[[conductor]]
name = "up"
attach_y_m = 1.0
attach_z_m = 6.0
mass_kg_per_m = 0.8
sag_m = 8.0
[[conductor]]
name = "low"
attach_y_m = -2.0
perturb_z_m = -0.3
"""


def _scenario(text: str = TWO):
    return parse_scenario(tomllib.loads(text), "two")


def test_each_conductors_rows_are_its_run_alone_moved_to_its_attachments():
    sc = _scenario()
    sim = simulate(sc)
    assert isinstance(sim, LineSimulation)
    frames = list(sim.frames())
    n = sc.line.n_spans
    for c, cond in enumerate(sc.conductors):
        alone = list(simulate(cond.scenario).frames())
        assert len(alone) == len(frames)
        shift = np.array([0.0, cond.attach_y_m, cond.attach_z_m])
        for f, a in zip(frames, alone, strict=True):
            assert f.t_s == pytest.approx(a.t_s, rel=1e-14)  # t* / omega_ref of each conductor's own scales
            np.testing.assert_array_equal(f.cable_xyz[c * n : (c + 1) * n], a.cable_xyz + shift)
            k = len(a.string_pivot_xyz)
            np.testing.assert_array_equal(f.string_end_xyz[c * k : (c + 1) * k], a.string_end_xyz + shift)
            assert f.section_tension_N[c] == a.tension_N
    last = frames[-1]
    assert last.tension_N == max(last.section_tension_N)


def test_the_towers_carry_the_sum_of_the_conductors_loads():
    sc = _scenario()
    frames = list(simulate(sc).frames())
    alone = [list(simulate(c.scenario).frames()) for c in sc.conductors]
    for k, f in enumerate(frames):
        np.testing.assert_allclose(f.tower_load_N, sum(a[k].tower_load_N for a in alone), rtol=1e-13, atol=1e-9)
        assert f.energy_J == pytest.approx(sum(a[k].energy_J for a in alone), rel=1e-13)
        assert f.work_in_J == pytest.approx(sum(a[k].work_in_J for a in alone), rel=1e-12, abs=1e-9)


def test_an_inner_towers_static_vertical_load_is_the_sum_of_m_g_l():
    """At rest in still air an inner suspension tower carries each conductor's weight of one unstretched span."""
    text = TWO.replace("[wind]\nspeed_m_s = 10.0\nalpha0_deg = 40.0\n", "").replace("perturb_z_m = 0.2", "factor = 1.0")
    text = text.replace("perturb_z_m = -0.3\n", "")
    sc = _scenario(text)
    sim = simulate(sc)
    info = sim.info()
    expected = sum(c.scenario.line.m * 9.8 * simulate(c.scenario).statics.L for c in sc.conductors)
    assert info.static_tower_load_N[1][0] == pytest.approx(expected, rel=5e-3)
    first = next(iter(sim.frames()))
    assert first.tower_load_N[1, 0] == pytest.approx(expected, rel=5e-3)


def test_one_time_step_for_all_the_smallest_any_conductor_needs():
    sc = _scenario().with_overrides(cfl=0.9)
    sim = simulate(sc)
    alone = [simulate(c.scenario.with_overrides(cfl=0.9)) for c in sc.conductors]
    assert sim.dt_s == min(a.dt_s for a in alone)
    assert {s.dt_s for s in sim.sims} == {sim.dt_s}


def test_the_geometry_and_info_describe_every_conductor():
    sc = _scenario()
    info = simulate(sc).info()
    g = info.geometry
    assert [c.name for c in g.conductors] == ["up", "low"] == [c.name for c in info.conductors]
    assert g.n_rows == 4 and list(g.row_conductor) == [0, 0, 1, 1] and list(g.row_span) == [0, 1, 0, 1]
    assert g.row_label(3) == "low span 2"
    np.testing.assert_array_equal(g.row_offset_m[:, 1:], [[1, 6], [1, 6], [-2, 0], [-2, 0]])
    assert [s.label for s in info.sections] == ["up", "low"]
    up = info.conductors[0]
    assert (up.mass_kg_per_m, up.sag_m) == (0.8, pytest.approx(8.0))
    assert info.span_sags_m[:2] == pytest.approx((8.0, 8.0)) and info.span_sags_m[2:] == pytest.approx((9.0, 9.0))
    # an arm at each conductor's string pivot at the suspension tower, its attachment at the dead ends
    arms_z = sorted({round(float(a[0, 2]), 9) for a in g.cross_arms if a[0, 0] == 320.0})
    assert arms_z == [3.0, 9.0]
    assert g.tower_top[1, 2] == 9.0 and g.tower_top[0, 2] == 6.0


def test_conductors_with_tension_sections_run_each_section_of_each():
    sc = load_scenario("line-sections")
    text = scenario_to_toml(sc) + '\n[[conductor]]\nname = "A"\n\n[[conductor]]\nname = "B"\nattach_y_m = 6.0\n'
    sc2 = parse_scenario(tomllib.loads(text), "x").with_overrides(t_end_s=1.0)
    sim = simulate(sc2)
    info = sim.info()
    n_sec = len(sc.sections)
    assert len(info.sections) == 2 * n_sec
    labels = [s.label for s in info.sections]
    assert labels[: n_sec + 1] == [f"A section {k + 1}" for k in range(n_sec)] + ["B section 1"]
    f = next(iter(sim.frames()))
    assert f.cable_xyz.shape[0] == 2 * sc.n_spans_total
    one = next(iter(simulate(sc.with_overrides(t_end_s=1.0)).frames()))
    np.testing.assert_allclose(f.tower_load_N, 2 * one.tower_load_N, rtol=1e-12, atol=1e-6)
