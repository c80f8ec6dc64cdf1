"""Compiled (numba) kernels of the upwind scheme: the step of `upwind.Upwind` (eqs 4.10, 4.46-4.51),
the tension integral (eq 3.18 with the exact piecewise-linear w^2 of `model.w2_segments`) and a
driver that runs many steps in one call (tension, stability check, support pulls included).

Each expression is written in the order of the numpy code, so both round alike; only the sums over
nodes run in a different order (sequential here, pairwise in numpy).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Status codes of the multi-step drivers (shared by every compiled scheme).
OK, UNSTABLE, NONFINITE = 0, 1, 2


@njit(cache=True)
def step(v, w, T, t_star, dt, ds, rate, c_reg):  # pragma: no cover - compiled
    """One step in place; ds, rate, c_reg: cell size, boundary rate of v and regularising speed per row."""
    c = math.sqrt(T) if T > 0.0 else 0.0
    rows, n1 = v.shape
    for i in range(rows):
        nu = c * dt / ds[i]
        r = dt / ds[i]
        cm = max(c, c_reg[i])
        inv_c = c / (cm * cm)
        v0, w0, v1, w1 = v[i, 0], w[i, 0], v[i, 1], w[i, 1]
        va, wa = v[i, n1 - 1], w[i, n1 - 1]
        vb_, wb_ = v[i, n1 - 2], w[i, n1 - 2]
        vp, wp, vc, wc = v0, w0, v1, w1
        for j in range(1, n1 - 1):
            vn, wn = v[i, j + 1], w[i, j + 1]
            v[i, j] = vc + (0.5 * nu * (vn - 2.0 * vc + vp) + 0.5 * c * nu * (wn - wp))
            w[i, j] = wc + (0.5 * r * (vn - vp) + 0.5 * nu * (wn - 2.0 * wc + wp))
            vp, wp, vc, wc = vc, wc, vn, wn
        vb_old = rate[i] * t_star
        vb_new = rate[i] * (t_star + dt)
        jump = (vb_new - vb_old) * inv_c
        w[i, 0] = w0 + (nu * (w1 - w0) + r * (v1 - v0) - jump)
        w[i, n1 - 1] = wa + (nu * (wb_ - wa) - r * (vb_ - va) + jump)
        v[i, 0] = vb_new
        v[i, n1 - 1] = vb_new


@njit(cache=True)
def w2_per_span(w, ds, out):  # pragma: no cover - compiled
    """integral w^2 per row of the piecewise-linear interpolant (`model.w2_segments`); ds per row."""
    rows, n1 = w.shape
    for i in range(rows):
        acc = 0.0
        h = ds[i]
        for j in range(n1 - 1):
            a, b = w[i, j], w[i, j + 1]
            acc += h * (a * a + a * b + b * b) / 3.0
        out[i] = acc
    return out


@njit(cache=True)
def tension(w, ds, S0, n_tension, buf):  # pragma: no cover - compiled
    """T* = S0 + (1/(2 Lambda)) sum over rows of integral w^2 (Lambda = N for equal spans)."""
    w2_per_span(w, ds, buf)
    return S0 + buf.sum() / (2.0 * n_tension)


@njit(cache=True)
def advance(v, w, T, n0, n, dt, ds, rate, c_reg, S0, n_tension, limit, n_pull, Ts, first_neg):  # pragma: no cover
    """Steps n0 -> n0 + n (t* = step dt). Ts[i]: T* after step i; first_neg[k]: first i at which the
    pull on inner support k + 1 of the first n_pull rows is negative (-1: never).
    Returns (steps done, status): UNSTABLE before a step whose c dt/ds > limit, NONFINITE after one."""
    buf = np.empty(v.shape[0])
    ds_min = ds.min()
    for i in range(n):
        c = math.sqrt(T) if T > 0.0 else 0.0
        if c * dt / ds_min > limit * (1.0 + 1e-12):
            return i, UNSTABLE
        step(v, w, T, (n0 + i) * dt, dt, ds, rate, c_reg)
        T = tension(w, ds, S0, n_tension, buf)
        Ts[i] = T
        if not math.isfinite(T):
            return i, NONFINITE
        Tp = max(T, 0.0)
        for k in range(n_pull - 1):
            if first_neg[k] < 0 and Tp * (w[k, w.shape[1] - 1] - w[k + 1, 0]) < 0.0:
                first_neg[k] = i
    return n, OK
