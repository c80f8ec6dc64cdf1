"""The unloaded-string flag and the frames' support pull take one quantity that converges with the grid
(issue 19, "The unloaded-string flag depends on the scheme").

The pull was T+ (w(1; k) - w(0; k + 1)) with w the end value of each span's slope: where the kinks from the
supports arrive a scheme smears and overshoots, so the flag of thesis-15m came at 0.80-1.15 s depending on
scheme and grid (ader5 0.904 / 0.843 / 0.796 s at 100 / 200 / 400 cells, upwind 1.153 / 1.102 / 1.074 s) and
at 3.2 s or 14.4 s or never on thesis-6m. Now the end slope is measured over the strips of 0.2 of the span
next to the support (`solver.model.cable.end_slopes`): w~(0) = (4 Y*(delta) - Y*(2 delta)) / (2 delta).
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.model import cable, physics_nb
from solver.schemes import kernels, names

#: The issue's bound: the registered schemes at 200 cells agree on the flag within this [s] on thesis-15m.
AGREE_S = 0.05


def flag_times(scheme: str, cells: int, t_end_s: float = 1.5, **more) -> list[tuple[float, int]]:
    """(t [s], support) of every unloaded-string event of thesis-15m with `scheme` at `cells` cells per span."""
    sc = load_scenario("thesis-15m").with_overrides(scheme=scheme, cells_per_span=cells, t_end_s=t_end_s, **more)
    sim = Simulation(sc)
    for _ in sim.batches():
        pass
    return [(sim.statics.seconds(t), k) for t, k in sim.stats.unloaded_events]


def test_registered_schemes_agree_on_the_flag_at_200_cells():
    """Every registered scheme flags support 1 of thesis-15m once, all within AGREE_S of each other (before:
    0.843 s for ader5 to 1.102 s for upwind, 0.259 s apart; now 1.164-1.182 s)."""
    times = {}
    for name in names():
        events = flag_times(name, 200)
        assert [k for _, k in events] == [1], (name, events)
        times[name] = events[0][0]
    spread = max(times.values()) - min(times.values())
    assert spread <= AGREE_S, times


def test_the_flag_converges_with_the_grid():
    """The first-order upwind scheme (the slowest to converge) moves less from 200 to 400 cells than from 100 to
    200, and at 400 cells lies within 0.01 s of ader4 and modal there (before, at cfl 0.8: upwind at 400 cells
    1.076 s, ader4 0.996 s, 0.080 s away)."""
    up = [flag_times("upwind", m, cfl=0.8)[0][0] for m in (100, 200, 400)]
    assert abs(up[2] - up[1]) < abs(up[1] - up[0])
    for other in ("ader4", "modal"):
        assert abs(flag_times(other, 400, cfl=0.8)[0][0] - up[2]) < 0.01, other


@pytest.mark.parametrize("kind", ["numba", "numpy"])
@pytest.mark.parametrize("scheme", ["upwind", "ader3", "ader2-eno", "ader5", "modal"])
def test_frames_report_the_flagged_pull(scheme, kind, monkeypatch):
    """With a frame every step, the first frame whose support_pull_N is negative is the frame of the flag's step,
    and the pull in newtons is T_ref eps T+ (w~(1; 1) - w~(0; 2)) of the frame's own nodes."""
    monkeypatch.setenv(kernels.ENV, kind)
    sc = load_scenario("thesis-15m").with_overrides(scheme=scheme, cells_per_span=60, t_end_s=1.4, every_steps=1)
    sim = Simulation(sc)
    frames = [f for b in sim.batches() for f in b.frames()]
    ((t_flag, k),) = sim.stats.unloaded_events
    neg = [f for f in frames if f.support_pull_N[k - 1] < 0.0]
    assert neg and neg[0].t_star == pytest.approx(t_flag, rel=1e-12)
    assert all(f.support_pull_N[k - 1] >= 0.0 for f in frames if f.t_star < t_flag * (1 - 1e-12))
    st, M = sim.statics, sc.numerics.cells_per_span
    K = cable.strip_nodes(M)
    d = K / M
    for f in frames[:: len(frames) // 7]:  # Y* from z of the drawn cable (the nodes' trapezoid), less the string lift
        Y = (f.cable_xyz[:, :, 2] - f.string_end_xyz[0, 2] * np.array([sim.s, 1.0 - sim.s])) / st.y_scale_m
        w1 = -(4.0 * Y[0, M - K] - Y[0, M - 2 * K]) / (2.0 * d)
        w0 = (4.0 * Y[1, K] - Y[1, 2 * K]) / (2.0 * d)
        scale = st.T_ref * st.eps * max(f.tension_star, 0.0)
        # the drawn Y* has each span's drift integral_0^1 w removed (a uniform shift of w): at most 2 |drift| here
        tol = scale * (2.0 * f.y_drift_star + 1e-9) + 1e-9 * st.T_ref * st.eps
        assert abs(f.support_pull_N[0] - scale * (w1 - w0)) <= tol


def test_end_slope_by_hand():
    """w~ is exact for linear w; a slope that is uniform over the strip next to the support is read as it is
    whatever lies beyond 2 delta; a kink inside the strips counts with the weights by hand; a spike at the
    support node itself enters with 3 / (4 K) only."""
    M = 100
    K = cable.strip_nodes(M)
    assert K == 10 and cable.STRIP == physics_nb.STRIP == 0.1
    s = np.linspace(0.0, 1.0, M + 1)
    w0, w1 = cable.end_slopes(np.stack([8.0 * s - 4.0, 2.5 - 3.0 * s]))
    np.testing.assert_allclose(w0, [-4.0, 2.5], atol=1e-13)
    np.testing.assert_allclose(w1, [4.0, -0.5], atol=1e-13)
    # a notch: w = 1 up to node 5, -3 from node 6 on. Means over nodes 0..10 (trapezoid):
    # (0.5 + 4 + 1 - 12 - 1.5) / 10 = -0.8, over 10..20: -3; w~ = (3 (-0.8) - (-3)) / 2 = 0.3
    notch = np.where(np.arange(M + 1) <= 5, 1.0, -3.0)[None, :]
    assert cable.end_slopes(notch)[0][0] == pytest.approx(0.3, abs=1e-14)
    far = np.where(np.arange(M + 1) <= 2 * K, 1.0, -3.0)[None, :]  # the kink beyond 2 delta
    assert cable.end_slopes(far)[0][0] == pytest.approx(1.0, abs=1e-14)
    spiked = notch.copy()
    spiked[0, 0] += 1.0
    assert cable.end_slopes(spiked)[0][0] - 0.3 == pytest.approx(0.75 / K, abs=1e-14)


@pytest.mark.parametrize("M", [1, 2, 4, 5, 9, 15, 200, 1001])
def test_compiled_end_slope_is_the_numpy_one(M):
    """`physics_nb.end_slope` (frames, upwind's run) against `cable.end_slopes`, on every grid size (K = 0 below
    5 cells: the end node alone)."""
    rng = np.random.default_rng(M)
    w = rng.normal(size=(3, M + 1))
    a0, a1 = cable.end_slopes(w)
    for i in range(3):
        assert physics_nb.end_slope(w, i, False) == pytest.approx(a0[i], rel=1e-13, abs=1e-13)
        assert physics_nb.end_slope(w, i, True) == pytest.approx(a1[i], rel=1e-13, abs=1e-13)
    if M < 5:
        np.testing.assert_array_equal(a0, w[:, 0])


@pytest.mark.parametrize("scheme", names())
def test_compiled_run_ends_are_the_end_slopes(scheme, monkeypatch):
    """The end slopes the compiled run driver flags on (each scheme's `run_ends`) are `end_slopes()` of the same
    state, the nodes' strips (ADER: the fixed stencils' weights on the averages, ENO the coefficients)."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sc = load_scenario("thesis-15m").with_overrides(scheme=scheme, cells_per_span=50, t_end_s=1.1, every_steps=10**6)
    sim = Simulation(sc)
    for _ in sim.batches():
        pass
    sch = sim.scheme
    step, nodes, state, prm = sch.compiled(None, sim.dt_star, sim.statics.S0)
    run_ends = importlib.import_module(step.py_func.__module__).run_ends
    w0, w1 = np.empty(2), np.empty(2)
    run_ends(state, prm, w0, w1)
    e0, e1 = sch.end_slopes()
    np.testing.assert_allclose(w0, e0, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(w1, e1, rtol=1e-11, atol=1e-11)
    assert np.ptp(np.concatenate([w0, w1])) > 0.1  # a state in motion, not the static one


@pytest.mark.parametrize("scheme", names())
def test_support_pull_at_rest_is_m_g_L_in_every_scheme(scheme):
    """The strips' slope is exact for the static w = 8 s - 4 in every scheme's nodes: each inner support of the
    steady thesis line carries m g L (tests/solver/run/test_frame_si_units.py derives it by hand)."""
    sc = load_scenario("thesis-steady").with_overrides(scheme=scheme, cells_per_span=50, t_end_star=1e-3, dt_star=1e-3)
    sim = Simulation(sc)
    f = next(iter(sim.frames()))
    np.testing.assert_allclose(f.support_pull_N, 1.0 * 9.8 * sim.statics.L, rtol=1e-9)
