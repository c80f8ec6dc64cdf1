"""Tower loads (issue 20, part 6): the cable's vertical, longitudinal and transverse load on every tower [N],
against hand calculations: at rest an inner suspension tower of the thesis line carries m g L (the weight of
one span's unstretched length) and each dead end half of it and the horizontal tension; under a steady mean
wind the transverse load is the wind force per length times the same length. numpy and numba agree; a line
of several tension sections joins them at its strain towers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import Simulation, load_scenario, simulate
from solver.model.aero import forces, load_aero
from solver.schemes import kernels


def _first_frame(sc, kernel="numba", monkeypatch=None):
    if monkeypatch is not None:
        monkeypatch.setenv(kernels.ENV, kernel)
    sim = simulate(sc)
    return sim, next(iter(sim.frames()))


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_thesis_line_at_rest(monkeypatch, kernel):
    sim, f = _first_frame(load_scenario("thesis-steady").with_overrides(t_end_s=0.1), kernel, monkeypatch)
    p, st = sim.scenario.line, sim.statics
    mgL = p.m * p.g * st.L  # the weight of one span's unstretched length
    assert mgL == pytest.approx(3140.6, abs=0.05)
    V, L, T = f.tower_load_N.T
    assert V[1] == pytest.approx(mgL, rel=5e-3) and V[0] == pytest.approx(mgL / 2, rel=5e-3) == V[2]
    assert L[0] == pytest.approx(st.static_tension_N, rel=1e-12) and L[2] == pytest.approx(-L[0], rel=1e-12)
    assert abs(L[1]) < 1e-6 * mgL and np.all(T == 0.0)
    np.testing.assert_allclose(f.tower_load_N, np.array(sim.info().static_tower_load_N), rtol=1e-9, atol=1e-9)
    assert f.tower_load_N[1, 0] == f.support_pull_N[0]  # the inner tower's vertical load is the support pull


def test_numpy_and_numba_agree_on_a_galloping_line(monkeypatch):
    sc = load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=3.0, cells_per_span=40)
    out = []
    for k in ("numba", "numpy"):
        monkeypatch.setenv(kernels.ENV, k)
        out.append(np.stack([f.tower_load_N for f in Simulation(sc).frames()]))
    assert out[0].shape == (out[0].shape[0], 3, 3) and np.abs(out[0][:, :, 2]).max() > 100.0
    np.testing.assert_allclose(out[0], out[1], rtol=1e-7, atol=1e-6)


def test_transverse_load_under_a_steady_mean_wind():
    """The static state under the mean wind: the inner tower's transverse load is F_y L, the wind force per
    length on the conductor at rest (0.5 rho U |U| d C_D at the static angle, from the aerodynamic set
    itself) times one span's length; the dead ends half of it."""
    sc = load_scenario("gallop-thesis-10ms")
    sim = Simulation(sc)
    w = sc.wind
    Fy, _ = forces(load_aero(w.aero), w.speed_m_s, w.air_density_kg_m3, sc.section.iced_diameter_m,
                   math.radians(w.alpha0_deg), np.zeros(1), np.zeros(1))  # fmt: skip
    load = float(Fy[0]) * sim.statics.L
    static = np.array(sim.info().static_tower_load_wind_N)
    assert static[1, 2] == pytest.approx(load, rel=1e-2) and static[0, 2] == pytest.approx(load / 2, rel=1e-2)
    f = next(iter(sim.frames()))  # the run starts at that state
    assert f.tower_load_N[1, 2] == pytest.approx(load, rel=1e-2)


def test_a_swinging_string_loads_its_tower_along_the_line():
    """thesis-asym (one span released, the other at rest): the strings swing; an inner tower's longitudinal load
    is its vertical load times tan(swing), a dead end's is the horizontal tension."""
    sim = Simulation(load_scenario("thesis-asym").with_overrides(t_end_s=3.0))
    frames = list(sim.frames())
    f = max(frames, key=lambda f: abs(f.string_swing_deg[0]))
    V, L, _ = f.tower_load_N.T
    assert abs(f.string_swing_deg[0]) > 0.5
    assert L[1] == pytest.approx(V[1] * math.tan(math.radians(f.string_swing_deg[0])), rel=1e-9)
    assert L[0] == pytest.approx(f.tension_N, rel=1e-12) and L[-1] == pytest.approx(-f.tension_N, rel=1e-12)


def test_sections_share_their_strain_towers():
    sc = load_scenario("line-sections").with_overrides(t_end_s=0.1)
    sim = simulate(sc)
    f = next(iter(sim.frames()))
    n = sum(p.n_spans for p in sc.sections)
    assert f.tower_load_N.shape == (n + 1, 3)
    k = sc.sections[0].n_spans  # the first strain tower: the two sections' tensions pull it apart
    T1, T2 = f.section_tension_N[:2]
    assert f.tower_load_N[k, 1] == pytest.approx(T2 - T1, rel=1e-9, abs=1e-6)
    assert f.tower_load_N[0, 1] == pytest.approx(T1, rel=1e-12)
    static = np.array(sim.info().static_tower_load_N)  # the line's towers, the strain towers joined
    assert static.shape == (n + 1, 3)
    s1, s2 = (sim.sims[j].info().static_tower_load_N for j in (0, 1))
    assert static[k, 0] == pytest.approx(s1[-1][0] + s2[0][0], rel=1e-12)
