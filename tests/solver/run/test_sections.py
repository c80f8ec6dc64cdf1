"""Lines of tension sections with spans of different lengths (docs/sections.md)."""

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from solver import InputError, LineParams, load_scenario, simulate, solve_statics
from solver.model.statics import ruling_span
from solver.scenario import InitialShape, parse_scenario, scenario_to_toml
from tests.conftest import series

TWO_SECTIONS = """
name = "two"
[line]
mass_kg_per_m = 1.0
EA_N = 2.156e7
string_length_m = 3.0
[[line.section]]
spans_m = [320.0, 250.0, 400.0]
sag_m = 9.0
[[line.section]]
span_m = 300.0
n_spans = 2
tension_N = 12000.0
[initial]
factor = 0.9
[numerics]
scheme = "ader3"
cells_per_span = 24
[run]
t_end_s = 8.0
"""


def _doc(text: str = TWO_SECTIONS, **line):
    d = tomllib.loads(text)
    d["line"].update(line)
    return d


def _section(spans, scheme="ader3", cells=40, t_end_s=20.0, initial=None):
    sc = load_scenario("thesis-steady")
    line = LineParams(spans_m=tuple(spans), sag=9.0, string_length=3.0)
    init = initial if initial is not None else (sc.initial[0],) * len(spans)
    return dataclasses.replace(sc, line=line, initial=init).with_overrides(
        scheme=scheme, cells_per_span=cells, t_end_s=t_end_s, cfl=0.9
    )


def test_ruling_span_and_section_statics():
    assert ruling_span([320.0, 320.0, 320.0]) == 320.0
    assert ruling_span([300.0, 400.0]) == pytest.approx(math.sqrt((300**3 + 400**3) / 700))
    st = solve_statics(LineParams(spans_m=(320.0, 250.0, 400.0), sag=9.0))
    # lengths solve lambda (1 + eps^2 mu) - (8/3) eps^2 lambda^3 = S_n / L; the coupling offsets make
    # T0* = S0 + (8/3) sum lambda^3 / Lambda equal mu exactly (strings plumb at rest)
    e2 = st.eps**2
    lam = st.lengths
    lhs = lam * (1 + e2 * st.mu) - (8 / 3) * e2 * lam**3
    np.testing.assert_allclose(lhs, np.array([320, 250, 400]) / st.L, rtol=1e-14)
    assert st.S0 + (8 / 3) * np.sum(lam**3) / np.sum(lam) == pytest.approx(st.mu, rel=1e-13)
    equal = solve_statics(LineParams(spans_m=(320.0, 320.0), sag=9.0))
    assert np.all(equal.lengths == 1.0) and equal.S0 == solve_statics(LineParams()).S0


@pytest.mark.parametrize("scheme", ["upwind", "ader3"])
def test_unequal_spans_steady_state_stays_steady(scheme):
    sim = simulate(_section([320.0, 250.0, 400.0], scheme=scheme))
    frames = list(sim.frames())
    T = series(frames, "tension_N")
    assert np.ptp(T) < 1e-10 * T[0]
    assert np.max(np.abs(frames[-1].cable_xyz - frames[0].cable_xyz)) < 1e-9
    assert np.max(np.abs(frames[0].string_swing_deg)) < 1e-12  # strings hang plumb
    # every span's sag scales with its length squared at the section's one tension
    sags = -frames[0].cable_xyz[:, sim.scheme.cells // 2, 2]
    np.testing.assert_allclose(sags, sim.info().span_sags_m, rtol=1e-12)
    H, m, g = T[0], sim.statics.params.m, sim.statics.params.g
    # the parabola m g S^2 / (8 H), to the model's O(eps^2) (0.3 % on the thesis span, MODEL.md section 1)
    np.testing.assert_allclose(sags, m * g * np.array([320.0, 250.0, 400.0]) ** 2 / (8 * H), rtol=5e-3)


def test_equal_spans_given_as_a_list_match_n_spans_bit_for_bit():
    a = list(simulate(_section([320.0, 320.0], t_end_s=5.0, initial=None)).frames())
    sc = load_scenario("thesis-steady").with_overrides(scheme="ader3", cells_per_span=40, t_end_s=5.0, cfl=0.9)
    b = list(simulate(sc).frames())
    assert np.array_equal(series(a, "tension_N"), series(b, "tension_N"))


def test_energy_is_conserved_and_converges_on_unequal_spans():
    drifts = []
    for cells in (20, 40, 80):
        sc = _section([320.0, 250.0, 400.0], scheme="ader3", cells=cells, t_end_s=10.0)
        moved = tuple(dataclasses.replace(s, kind="factor", value=0.85) for s in sc.initial)
        sc = dataclasses.replace(sc, initial=moved)
        frames = list(simulate(sc).frames())
        E = series(frames, "energy_J")
        assert np.ptp(series(frames, "tension_N")) > 0.2 * frames[0].tension_N  # it really moves
        drifts.append(abs(E[-1] - E[0]))
    assert drifts[2] < drifts[1] < drifts[0]
    assert drifts[1] / drifts[2] > 3.0  # the scheme's dissipation shrinks at its order


def test_span_frequency_follows_its_own_length():
    """An antisymmetric (two-loop) mode of one span leaves the tension unchanged to first order and
    rings at f = sqrt(H/m) / S_n: the per-span wave speed in physical units."""
    base = load_scenario("thesis-steady")
    spans = [320.0, 250.0, 400.0]
    sag = simulate(_section(spans)).info().span_sags_m[1]
    x = np.linspace(0.0, spans[1], 81)
    z = 4 * sag * (x / spans[1]) * (x / spans[1] - 1) + 0.05 * np.sin(2 * np.pi * x / spans[1])
    z[[0, -1]] = 0.0
    bumped = InitialShape("profile", 1.0, tuple(x), tuple(z))
    sc = _section(spans, scheme="ader3", cells=60, t_end_s=30.0, initial=(base.initial[0], bumped, base.initial[0]))
    sc = sc.with_overrides(every_steps=1)
    sim = simulate(sc)
    frames = list(sim.frames())
    q = sim.scheme.cells // 4  # quarter point of span 2, the mode's antinode
    z = np.array([f.cable_xyz[1, q, 2] for f in frames])
    t = series(frames, "t_s")
    z = z - z.mean()
    ups = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    tc = t[ups] - z[ups] * (t[ups + 1] - t[ups]) / (z[ups + 1] - z[ups])
    period = np.mean(np.diff(tc))
    H, m = frames[0].tension_N, sim.statics.params.m
    assert period == pytest.approx(spans[1] / math.sqrt(H / m), rel=5e-3)


def test_two_sections_run_as_two_independent_lines():
    sc = parse_scenario(_doc(), "two")
    line = simulate(sc)
    frames = list(line.frames())
    info = line.info()
    assert [s.n_spans for s in info.sections] == [3, 2] and info.n_spans == 5
    assert info.sections[1].static_tension_N == pytest.approx(12000.0, rel=1e-10)
    g = info.geometry
    np.testing.assert_allclose(g.tower_top[:, 0], [0, 320, 570, 970, 1270, 1570])
    assert list(g.strain_towers) == [True, False, False, True, False, True]
    np.testing.assert_allclose(g.tower_top[:, 2], [0, 3, 3, 0, 3, 0])
    f = frames[-1]
    assert f.string_pivot_xyz.shape == (3, 3) and f.support_pull_N.shape == (3,)
    np.testing.assert_allclose(f.string_pivot_xyz[:, 0], g.tower_top[g.string_towers, 0])
    np.testing.assert_allclose(f.cable_xyz[3, 0, :], [970.0, 0.0, 0.0], atol=1e-12)  # held at the strain tower
    # each section equals its own run with the line's common time step
    for k in range(2):
        dt = line.sims[k].dt_star
        ov = {"dt_star": dt, "every_steps": line.every_steps, "t_end_star": line.n_steps * dt}
        alone = simulate(sc.section_scenario(k).with_overrides(**ov))
        T_alone = series(list(alone.frames()), "tension_N")
        T_line = np.array([fr.section_tension_N[k] for fr in frames])
        assert np.max(np.abs(T_alone - T_line)) <= 1e-9 * T_alone.max()
    T = np.array([fr.section_tension_N for fr in frames])
    np.testing.assert_array_equal(series(frames, "tension_N"), T.max(axis=1))
    assert line.stats.section_tension_max_N == pytest.approx(list(T.max(axis=0)), rel=0.05)
    assert line.stats.tension_max_star * info.T_ref_N == pytest.approx(max(line.stats.section_tension_max_N))


def test_sections_round_trip_through_toml():
    sc = parse_scenario(_doc(), "two")
    back = parse_scenario(tomllib.loads(scenario_to_toml(sc)), "two")
    assert back.sections == sc.sections and back.initial == sc.initial


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ({"span_m": 300.0}, "per section, not in"),
        ({"section": [{"spans_m": [300.0]}]}, "needs sag_m or tension_N"),
        ({"section": [{"sag_m": 9.0}]}, "needs spans_m"),
        ({"section": [{"spans_m": [300.0, -1.0], "sag_m": 9.0}]}, "spans_m must be a non-empty list"),
        ({"section": [{"spans_m": [300.0], "span_m": 300.0, "sag_m": 9.0}]}, "spans_m or span_m"),
        ({"section": [{"spans_m": [300.0], "sag_m": 9.0, "tension_N": 1e4}]}, "only one of sag_m, tension_N"),
        ({"section": [{"spans_m": [300.0], "tension_N": 5.0}]}, "tension_N 5 N is outside"),
        ({"section": [{"spans_m": [300.0], "sag_m": 9.0, "colour": 1}]}, "unknown key 'colour'"),
        ({"section": "x"}, "one or more tables"),
    ],
)
def test_bad_sections_are_one_line_errors(line, message):
    d = _doc()
    if "section" in line and "span_m" not in line:
        d["line"]["section"] = line["section"]
    else:
        d["line"].update(line)
    with pytest.raises(InputError, match=message):
        parse_scenario(d, "bad")


def test_initial_span_entries_count_the_whole_line():
    d = _doc()
    del d["initial"]["factor"]
    d["initial"]["span"] = [{"factor": 1.0}] * 4
    with pytest.raises(InputError, match=r"one entry per span \(5\)"):
        parse_scenario(d, "bad")


def test_modal_refuses_unequal_spans():
    with pytest.raises(InputError, match="equal length"):
        simulate(_section([320.0, 250.0], scheme="modal"))


@pytest.mark.parametrize("span", [250.0, 327.2, 420.0])
@pytest.mark.parametrize("tension", [15000.0, 32105.0, 60000.0])
def test_a_section_strung_to_a_tension_has_that_tension(span, tension):
    d = tomllib.loads(TWO_SECTIONS)
    d["line"] = {
        "conductor": "drake",
        "ice_thickness_m": 0.025,
        "section": [{"spans_m": [span, 300.0], "tension_N": tension}],
    }
    sc = parse_scenario(d, "one")
    assert solve_statics(sc.line).static_tension_N == pytest.approx(tension, rel=1e-10)


def test_a_tension_below_what_the_span_can_hang_at_is_a_one_line_error():
    d = tomllib.loads(TWO_SECTIONS)
    d["line"] = {
        "conductor": "drake",
        "ice_thickness_m": 0.025,
        "section": [{"spans_m": [420.0, 300.0], "tension_N": 12000.0}],
    }
    with pytest.raises(InputError, match=r"at the largest sag it allows \(93.\d+ m\) the tension is 129\d\d.\d* N"):
        parse_scenario(d, "low")
