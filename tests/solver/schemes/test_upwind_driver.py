"""The compiled run driver (`compiled_loop.run`) with the upwind kernel: whatever the number of steps and
however it returns (done, unstable before a step, non-finite after one), it leaves in (v, w) the very
numbers of the in-place step applied one step at a time, with the tension law after each."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.model.physics_nb import NONFINITE, OK, UNSTABLE
from solver.schemes import kernels
from solver.schemes import upwind_nb as u
from tests.fast_kernels import advance


def _sim(monkeypatch, seed=1) -> Simulation:
    monkeypatch.setenv(kernels.ENV, "numba")
    sc = load_scenario("thesis-8m")
    sim = Simulation(sc.with_overrides(scheme="upwind", cells_per_span=50, dt_star=1e-3))
    rng = np.random.default_rng(seed)
    sim.scheme.v[:] = rng.normal(size=sim.scheme.v.shape) * 1e-3
    sim.scheme.w[:] += rng.normal(size=sim.scheme.w.shape) * 1e-3
    return sim


def by_steps(sim, v, w, T, n):
    s, buf, Ts = sim.scheme, np.empty(v.shape[0]), []
    for i in range(n):
        u.step(v, w, T, i * sim.dt_star, sim.dt_star, s.ds_rows, s._rates(), s.c_reg, float(s.tension_spans))
        T = sim.statics.S0 + u.w2_per_span(w, s.ds_rows, buf).sum() / (2.0 * s.tension_spans)
        Ts.append(T)
    return np.array(Ts)


@pytest.mark.parametrize("n", [1, 2, 7, 8, 33])
def test_driver_equals_step_by_step(monkeypatch, n):
    sim = _sim(monkeypatch)
    s = sim.scheme
    va, wa = s.v.copy(), s.w.copy()
    T0 = float(sim.statics.S0 + u.w2_per_span(s.w, s.ds_rows, np.empty(2)).sum() / 4.0)
    want = by_steps(sim, va, wa, T0, n)
    Ts, _, status, _, batch = advance(sim, s.compiled(None, sim.dt_star, sim.statics.S0), T0, 0, n, limit=10.0)
    assert status == OK and np.array_equal(s.v, va) and np.array_equal(s.w, wa) and np.array_equal(Ts, want)
    assert batch.tension_star[0] == Ts[-1] and batch.step[0] == n and batch.t_star[0] == n * sim.dt_star


def test_unstable_and_non_finite_returns_leave_the_state_in_place(monkeypatch):
    sim = _sim(monkeypatch)
    s, dt = sim.scheme, sim.dt_star
    v0, w0 = s.v.copy(), s.w.copy()
    T0 = float(sim.statics.S0 + u.w2_per_span(s.w, s.ds_rows, np.empty(2)).sum() / 4.0)
    T = np.concatenate([[T0], by_steps(sim, v0.copy(), w0.copy(), T0, 60)])  # T before step i
    k = next(k for k in range(1, 60) if T[k] > T[:k].max())  # a CFL limit between stops before step k + 1
    cfl = np.sqrt(T) * dt / s.ds_min
    limit = 0.5 * (cfl[:k].max() + cfl[k])
    va, wa = v0.copy(), w0.copy()
    by_steps(sim, va, wa, T0, k)
    Ts, _, status, _, _ = advance(sim, s.compiled(None, dt, sim.statics.S0), T0, 0, 60, limit=limit)
    assert status == UNSTABLE and Ts.size == k
    assert np.array_equal(s.v, va) and np.array_equal(s.w, wa)
    s.v[:], s.w[:] = v0, w0
    s.w[1, 7] = math.nan
    Ts, _, status, _, _ = advance(sim, s.compiled(None, dt, sim.statics.S0), T0, 0, 10, limit=10.0)
    assert status == NONFINITE and Ts.size == 1 and np.isnan(Ts[0]) and np.isfinite(s.v[0]).all()
