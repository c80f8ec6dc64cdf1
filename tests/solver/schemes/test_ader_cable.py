"""ADER on the cable: steady state, slack cases, and the order with the time-varying tension."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import Simulation, load_scenario, schemes, solve_statics
from solver.schemes.ader import Ader

#: kernel comparisons on slack starts, for every scheme (`gallop run` refuses some there)
pytestmark = pytest.mark.usefixtures("allow_slack_starts")

ADER = [n for n in schemes.names() if issubclass(schemes.get(n), Ader)]


@pytest.mark.parametrize("name", ADER)
def test_steady_state_stays_steady(name):
    sc = load_scenario("thesis-steady").with_overrides(scheme=name, cells_per_span=40, cfl=0.9, t_end_s=None)
    sim = Simulation(sc)
    frames = list(sim.frames())
    assert frames[-1].t_star >= 10.0 - 1e-9
    T0, z0 = frames[0].tension_star, frames[0].cable_xyz[..., 2]
    assert abs(T0 - sim.statics.mu) < 1e-12
    for f in frames:
        assert abs(f.tension_star - T0) <= 1e-9 * T0
        assert np.max(np.abs(f.cable_xyz[..., 2] - z0)) < 1e-9


@pytest.mark.parametrize("case", ["thesis-6m", "thesis-15m", "thesis-asym"])
@pytest.mark.parametrize("name", ADER)
def test_slack_cases_finite(name, case):
    sc = load_scenario(case).with_overrides(scheme=name, cells_per_span=40, cfl=0.9)
    sim = Simulation(sc)
    frames = list(sim.frames())
    assert frames[-1].t_star >= 10.0 - 1e-9
    assert sim.stats.slack_time_star > 0.0  # these cases do go slack
    for f in frames:
        assert math.isfinite(f.tension_star) and math.isfinite(f.energy_star)
        assert f.tension_N >= 0.0 and np.all(np.isfinite(f.cable_xyz))


def _tension_history(name: str, cells: int, t_end: float = 1.0) -> np.ndarray:
    """One span of the thesis line, static shape, released with v0 = a sin(2 pi s) (smooth to third order
    at the corners: T*'(0) = 0 by antisymmetry), the tension law moving T*. T* at t* = 0.05 k."""
    st = solve_statics(load_scenario("thesis-8m").line)
    scheme = schemes.get(name)(1, cells, st.mu)
    s = np.linspace(0.0, 1.0, cells + 1)[None, :]
    h = 1.0 / cells
    scheme.init_state(4.0 * s * (s - 1.0), np.zeros_like(s))
    j = np.arange(cells)
    scheme.v[0] = (
        0.5 * (np.cos(2 * np.pi * j * h) - np.cos(2 * np.pi * (j + 1) * h)) / (2 * np.pi * h)
    )  # exact averages
    scheme._coef = None  # the reconstruction cache: the state was set directly
    dt = 0.05 / math.ceil(0.05 / (0.5 * h / 1.2))
    out, t, T = [], 0.0, st.S0 + scheme.w2_per_span().sum() / 2.0
    for k in range(round(t_end / dt) + 1):
        if k % round(0.05 / dt) == 0:
            out.append(T)
        if k * dt >= t_end - 1e-12:
            break
        scheme.step(T, t, dt)
        t += dt
        T = st.S0 + scheme.w2_per_span().sum() / 2.0
    return np.array(out)


@pytest.mark.parametrize("name,order", [("ader2", 2), ("ader3", 3), ("ader3-eno", 3), ("ader4", 4), ("ader5", 5)])
def test_cable_order_with_moving_tension(name, order):
    """Self-convergence of T*(t) with the tension law moving T* by 19 % of its mean: the predictor that
    carries T*', T*'', ... keeps the scheme's full order in time and at the span ends."""
    ref = _tension_history(name, 160)
    assert np.ptp(ref) > 0.05  # the tension really moves
    e = [np.max(np.abs(_tension_history(name, m) - ref)) for m in (20, 40)]
    assert math.log2(e[0] / e[1]) > order - 0.4, e
