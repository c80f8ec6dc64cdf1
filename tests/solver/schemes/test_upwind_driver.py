"""The compiled upwind driver steps between two pairs of arrays; whatever the number of steps and
however it returns (done, unstable before a step, non-finite after one), it leaves in (v, w) the very
numbers of the in-place step applied one step at a time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.schemes import upwind_nb as u


def state(rows=3, n1=51, seed=1):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(rows, n1)) * 1e-3, rng.normal(size=(rows, n1)) * 1e-3 + 0.5


def by_steps(v, w, T, n, dt, ds, rate, c_reg):
    buf, Ts = np.empty(v.shape[0]), []
    for i in range(n):
        u.step(v, w, T, i * dt, dt, ds, rate, c_reg)
        T = u.tension(w, ds, 0.3, v.shape[0], buf)
        Ts.append(T)
    return np.array(Ts)


@pytest.mark.parametrize("n", [1, 2, 7, 8, 33])
def test_driver_equals_step_by_step(n):
    v, w = state()
    ds, rate, c_reg = np.array([0.02, 0.025, 0.02]), np.full(3, 0.1), np.full(3, 1e-3)
    va, wa = v.copy(), w.copy()
    want = by_steps(va, wa, 0.3, n, 1e-3, ds, rate, c_reg)
    Ts, first = np.empty(n), np.full(2, -1)
    assert u.advance(v, w, 0.3, 0, n, 1e-3, ds, rate, c_reg, 0.3, 3, 10.0, 3, Ts, first) == (n, u.OK)
    assert np.array_equal(v, va) and np.array_equal(w, wa) and np.array_equal(Ts, want)


def test_unstable_and_non_finite_returns_leave_the_state_in_place():
    ds, rate, c_reg = np.full(3, 0.02), np.full(3, 0.05), np.full(3, 1e-3)
    dt = 1e-3
    v, w = state()
    T = np.concatenate([[0.3], by_steps(v.copy(), w.copy(), 0.3, 60, dt, ds, rate, c_reg)])  # T before step i
    # the first odd number of steps k after which T exceeds every tension before: a CFL limit between
    # the two makes the driver stop before step k + 1, after an odd number of steps
    k = next(k for k in range(1, 60, 2) if T[k] > T[:k].max())
    cfl = np.sqrt(T) * dt / 0.02
    limit = 0.5 * (cfl[:k].max() + cfl[k])
    va, wa = v.copy(), w.copy()
    by_steps(va, wa, 0.3, k, dt, ds, rate, c_reg)
    Ts, first = np.empty(60), np.full(2, -1)
    assert u.advance(v, w, 0.3, 0, 60, dt, ds, rate, c_reg, 0.3, 3, limit, 0, Ts, first) == (k, u.UNSTABLE)
    assert np.array_equal(v, va) and np.array_equal(w, wa)
    v, w = state()
    w[1, 7] = math.nan
    done, status = u.advance(v, w, 0.3, 0, 10, dt, ds, rate, c_reg, 0.3, 3, 10.0, 0, Ts, first)
    assert (done, status) == (0, u.NONFINITE) and np.isnan(w[1]).any() and np.isfinite(v[0]).all()
