"""The fused forced ader3 step (`solver/schemes/ader3_source_nb.py`, sources in the space-time predictor)
against the general compiled one (`ader_source_nb.run_step`, `Ader.fast` False) and the numpy per-step
reference (`Ader.step_forced`): the same runs to round-off.

gallop-thesis-10ms shortened (2 N rows, wind and damping): the tension after every step, the state, the
work and damping-loss accumulators and the run statistics; unequal spans (one cell size per row);
polynomial and no aerodynamics; slack (T* <= 0) and taut single steps of the kernels called directly;
the compiled force (`physics_nb.forces`: Cephes atan for libm's atan2, sqrt for hypot) against numpy's.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.model import physics_nb
from solver.schemes import ader3_source_nb, ader_source_nb, kernels
from solver.schemes.reconstruct import stencil_matrices
from tests.fast_kernels import assert_forced_runs_agree, close

pytest.importorskip("numba")

#: Relative agreement (sums in another order than the general kernel's and numpy's).
RTOL = 1e-11


def _sim(monkeypatch, sc, which: str) -> Simulation:
    """which: "fast" (ader3_source_nb), "general" (ader_source_nb) or "numpy" (per-step `step_forced`)."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sim = Simulation(sc)
    sim.scheme.fast = which == "fast"
    assert _module(sim).endswith("ader3_source_nb" if which == "fast" else "ader_source_nb")
    return sim


def _module(sim) -> str:
    """The module of the step the run driver gets."""
    return sim.scheme.compiled(sim.forcing, sim.dt_star, sim.statics.S0)[0].py_func.__module__


def _frames(monkeypatch, sim, which: str):
    with monkeypatch.context() as m:
        if which == "numpy":  # no compiled kernel: the per-step loop of `Simulation._frames`
            m.setattr(type(sim.scheme), "compiled", lambda self, *args: None)
        return list(sim.frames())


def _compare(monkeypatch, sc, ref: str = "general", rtol: float = RTOL) -> Simulation:
    runs = []
    for which in ("fast", ref):
        sim = _sim(monkeypatch, sc, which)
        runs.append((sim, _frames(monkeypatch, sim, which)))
    (a, fa), (b, fb) = runs
    assert_forced_runs_agree(a, fa, b, fb, rtol)
    assert a.scheme.t_star == pytest.approx(b.scheme.t_star, rel=1e-14)
    return a


def _wind(**kw):
    return load_scenario("gallop-thesis-10ms").with_overrides(**({"t_end_s": 4.0, "every_steps": 1} | kw))


@pytest.mark.parametrize("ref", ["general", "numpy"])
def test_every_step_matches(monkeypatch, ref):
    """A frame after every step: tension, energy, work, loss, positions, state against both references."""
    sim = _compare(monkeypatch, _wind(cells_per_span=20, t_end_s=3.0 if ref == "numpy" else 4.0), ref)
    assert sim.work_star > 0.0 and sim.loss_star > 0.0


def test_scenario_numerics_longer_run(monkeypatch):
    """The scenario's own numerics (40 cells, its frame cadence) over 12 s, against the general kernel."""
    sim = _compare(monkeypatch, load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=12.0), rtol=1e-10)
    assert sim.every_steps > 1


def test_unequal_spans(monkeypatch):
    """Three spans of different lengths: one cell size per row, Lambda the sum of the lengths."""
    sc = load_scenario("gallop-thesis-10ms")
    line = dataclasses.replace(sc.line, spans_m=(300.0, 340.0, 280.0))
    sc = dataclasses.replace(sc, line=line, initial=(sc.initial[0],) * 3)
    sim = _compare(monkeypatch, sc.with_overrides(cells_per_span=16, t_end_s=3.0, every_steps=5))
    assert np.ptp(sim.scheme.ds_rows) > 0.0 and sim.scheme.tension_spans != 3


@pytest.mark.parametrize("case", ["polynomial", "no-wind", "calm"])
def test_other_aerodynamics(monkeypatch, case):
    """A polynomial aero set (Den Hartog's cubic at alpha0 = 0), damping alone (no aero set), zero wind."""
    sc = _wind(cells_per_span=12, t_end_s=2.0, every_steps=4)
    if case == "polynomial":
        sc = dataclasses.replace(sc, wind=dataclasses.replace(sc.wind, aero="den-hartog-cubic", alpha0_deg=0.0))
    elif case == "no-wind":
        sc = dataclasses.replace(sc, wind=None)
    else:
        sc = dataclasses.replace(sc, wind=dataclasses.replace(sc.wind, speed_m_s=0.0))
    sim = _compare(monkeypatch, sc)
    assert sim.forcing is not None


def test_unstable_step_is_cut_as_in_general(monkeypatch):
    """A time step above the stability limit is cut (`solver.run.step_choice`) at the same step, to the same
    step, by the fused and the general kernel: the same frames, at the times of the uncut schedule."""
    out = []
    for which in ("fast", "general"):
        sim = _sim(monkeypatch, _wind(cells_per_span=20, every_steps=3), which)
        sim.dt_star *= 2.5
        dt0 = sim.dt_star
        frames = list(sim.frames())
        assert sim.stats.step_changes and "outran the step" in sim.stats.step_changes[0][2]
        assert np.allclose([f.t_star for f in frames[:-1]], 3 * dt0 * np.arange(len(frames) - 1), rtol=1e-12)
        out.append(([(f.t_star, f.tension_star) for f in frames], sim.stats.step_changes))
    assert out[0][1] == out[1][1]
    np.testing.assert_allclose(np.array(out[0][0]), np.array(out[1][0]), rtol=1e-9, atol=1e-12)


def test_switch_selects_the_kernel(monkeypatch):
    """`Ader.fast` False (or Strang splitting) runs the general kernel; the default the fused one."""
    for which, method, want in (("fast", None, "ader3_source_nb"), ("general", None, "ader_source_nb"),
                                ("fast", "strang", "ader_source_nb")):  # fmt: skip
        sim = Simulation(_wind(cells_per_span=12, t_end_s=0.5, every_steps=10))
        sim.scheme.fast = which == "fast"
        if method is not None:
            sim.scheme.source_method = method
        assert _module(sim).endswith(want)


@pytest.mark.parametrize("T", [0.9, -0.3])
def test_single_step_kernels(monkeypatch, T):
    """One step of the kernels on a galloping 3-D state, taut (T' and T'' carried) and slack (c = 0)."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sim = Simulation(_wind(cells_per_span=10, t_end_s=2.0, every_steps=50))
    list(sim.frames())
    s, f = sim.scheme, sim.forcing
    dt, t = sim.dt_star, s.t_star
    tabs = s._tabs(dt)
    out = []
    ds, rates, lam, N = s.ds_rows, s._rates(), float(s.tension_spans), f.n_spans
    for fast in (True, False):
        v, w = s.v.copy(), s.w.copy()
        if fast:
            ft = ader3_source_nb.tables(dt)
            wl = ader3_source_nb.step(v, w, T, t, dt, ds, rates, lam, tabs, stencil_matrices(3), ft, N, *f._nb_args)
        else:
            cv, cw = (c.copy() for c in s._coefficients())
            sc, st = ader_source_nb.scratch(*cv.shape), ader_source_nb.source_tables(3, dt)
            args = (T, t, dt, ds, rates, True, lam, tabs, st, True, N, *f._nb_args, sc)
            wl = ader_source_nb.step_into(v, w, cv, cw, *args)
        out.append((v, w, np.array(wl)))
    for a, b in zip(out[0], out[1], strict=True):
        close(a, b, 1e-13)
    assert not np.array_equal(out[0][0], s.v)


def test_atan2_to_rounding():
    """The branch-free atan2 of the force loop against math.atan2: within 2 ulps of pi over all quadrants,
    tiny and huge ratios, the axes and signed zeros (at (0, 0) it gives 0: the speed is 0 there)."""
    rng = np.random.default_rng(7)

    def sample() -> np.ndarray:
        wide = 10.0 ** rng.uniform(-300, 300, 20000) * rng.choice([-1, 1], 20000)
        return np.concatenate([rng.normal(0.0, 1.0, 20000), wide])

    y, x = sample(), sample()
    edge = [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (2.0, 2.0), (-1.0, -1.0),
            (0.66, 1.0), (2.4142135623730951, 1.0), (1e-300, 1e300), (0.0, 0.0)]  # fmt: skip
    y = np.concatenate([y, [e[0] for e in edge]])
    x = np.concatenate([x, [e[1] for e in edge]])
    ours = np.array([physics_nb.atan2(a, b) for a, b in zip(y, x, strict=True)])
    ref = np.array([math.atan2(a, b) for a, b in zip(y, x, strict=True)])
    ref[-1] = 0.0
    assert np.max(np.abs(ours - ref)) <= 2.0 * np.spacing(np.pi)
    small = np.abs(ref) < 0.5  # relative accuracy away from the axes' multiples of pi
    assert np.max(np.abs(ours - ref)[small] / np.maximum(np.abs(ref[small]), 1e-300)) <= 4.5e-16


@pytest.mark.parametrize("aero", ["iced-crescent-illustrative", "den-hartog-cubic", "bare-circular"])
def test_forces_match_numpy(aero):
    """`physics_nb.forces` (vectorised angle loop) against the numpy force (`Forcing.accelerations`), over
    velocities up to beyond the wind speed (relative wind reversed, angles clipped to the table)."""
    sc = load_scenario("gallop-thesis-10ms")
    sc = dataclasses.replace(sc, wind=dataclasses.replace(sc.wind, aero=aero))
    f = Simulation(sc.with_overrides(cells_per_span=8, t_end_s=0.1)).forcing
    aero_args, prm = f._nb_args
    rng = np.random.default_rng(3)
    n = 4000
    Y = np.concatenate([rng.normal(0.0, 0.5, n), rng.uniform(-6.0, 6.0, n)])
    Z = np.concatenate([rng.normal(0.0, 0.5, n), rng.uniform(-6.0, 6.0, n)])
    FY, FZ, A, SP = (np.empty(Y.size) for _ in range(4))
    physics_nb.forces(Y, Z, FY, FZ, A, SP, aero_args, prm)
    ay, az = f.accelerations(Y, Z)[:2]
    scale = np.max(np.abs(ay)) + np.max(np.abs(az)) + abs(prm[8]) + abs(prm[9])  # the total force's size
    assert np.max(np.abs(FY - ay)) <= 1e-13 * scale
    assert np.max(np.abs(FZ - az)) <= 1e-13 * scale


@pytest.mark.parametrize("knots", [13, 37])
def test_forces_pieces_selected_as_searched(knots):
    """The table's pieces evaluated at all points and selected (at most 16 pieces in a call) give the
    numbers of the search per point (one point a call: one piece; a 37-knot table over all angles: more
    than 16 pieces, the search), bit for bit."""
    from scipy.interpolate import CubicSpline

    f = Simulation(load_scenario("gallop-thesis-10ms").with_overrides(cells_per_span=8, t_end_s=0.1)).forcing
    _, prm = f._nb_args
    xs = np.linspace(-math.pi, math.pi, knots)
    cl, cd = CubicSpline(xs, 0.4 * np.sin(3 * xs)), CubicSpline(xs, 1.1 + 0.2 * np.cos(xs))
    aero = (physics_nb.TABLE, xs, np.ascontiguousarray(cl.c), np.ascontiguousarray(cd.c), np.zeros(1), np.zeros(1))
    rng = np.random.default_rng(5)
    Y, Z = rng.uniform(-8.0, 8.0, 3000), rng.uniform(-8.0, 8.0, 3000)  # every direction of the relative wind
    FY, FZ, A, SP = (np.empty(Y.size) for _ in range(4))
    physics_nb.forces(Y, Z, FY, FZ, A, SP, aero, prm)
    one = np.empty((Y.size, 2))
    for p in range(Y.size):
        fy, fz, a, sp = (np.empty(1) for _ in range(4))
        physics_nb.forces(Y[p : p + 1], Z[p : p + 1], fy, fz, a, sp, aero, prm)
        one[p] = fy[0], fz[0]
    assert np.array_equal(FY, one[:, 0]) and np.array_equal(FZ, one[:, 1])
