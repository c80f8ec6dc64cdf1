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
    """One step in place (`step_into` and a copy back); ds, rate, c_reg: cell size, boundary rate of v and
    regularising speed per row."""
    vo, wo = np.empty_like(v), np.empty_like(w)
    step_into(v, w, vo, wo, T, t_star, dt, ds, rate, c_reg)
    v[:] = vo
    w[:] = wo


@njit(cache=True)
def w2_per_span(w, ds, out):  # pragma: no cover - compiled
    """integral w^2 per row of the piecewise-linear interpolant (`model.w2_segments`); ds per row.
    Four running sums over the segments (j mod 4), so the additions do not wait on each other."""
    rows, n1 = w.shape
    m = n1 - 1
    for i in range(rows):
        wi = w[i]
        a0 = a1 = a2 = a3 = 0.0
        j = 0
        while j + 4 <= m:
            x0, x1, x2, x3, x4 = wi[j], wi[j + 1], wi[j + 2], wi[j + 3], wi[j + 4]
            a0 += x0 * x0 + x0 * x1 + x1 * x1
            a1 += x1 * x1 + x1 * x2 + x2 * x2
            a2 += x2 * x2 + x2 * x3 + x3 * x3
            a3 += x3 * x3 + x3 * x4 + x4 * x4
            j += 4
        while j < m:
            x0, x1 = wi[j], wi[j + 1]
            a0 += x0 * x0 + x0 * x1 + x1 * x1
            j += 1
        out[i] = ds[i] * ((a0 + a1) + (a2 + a3)) / 3.0
    return out


@njit(cache=True)
def tension(w, ds, S0, n_tension, buf):  # pragma: no cover - compiled
    """T* = S0 + (1/(2 Lambda)) sum over rows of integral w^2 (Lambda = N for equal spans)."""
    w2_per_span(w, ds, buf)
    return S0 + buf.sum() / (2.0 * n_tension)


@njit(cache=True)
def step_into(v, w, vo, wo, T, t_star, dt, ds, rate, c_reg):  # pragma: no cover - compiled
    """One step (eqs 4.10, 4.46-4.51) from (v, w) into (vo, wo); ds, rate, c_reg: cell size, boundary rate
    of v and regularising speed per row. Reading only old values lets the node loop vectorise."""
    c = math.sqrt(T) if T > 0.0 else 0.0
    rows, n1 = v.shape
    for i in range(rows):
        nu = c * dt / ds[i]
        r = dt / ds[i]
        cm = max(c, c_reg[i])
        inv_c = c / (cm * cm)
        vi, wi, voi, woi = v[i], w[i], vo[i], wo[i]
        for j in range(1, n1 - 1):
            vn, wn, vc, wc, vp, wp = vi[j + 1], wi[j + 1], vi[j], wi[j], vi[j - 1], wi[j - 1]
            voi[j] = vc + (0.5 * nu * (vn - 2.0 * vc + vp) + 0.5 * c * nu * (wn - wp))
            woi[j] = wc + (0.5 * r * (vn - vp) + 0.5 * nu * (wn - 2.0 * wc + wp))
        v0, w0, v1, w1 = vi[0], wi[0], vi[1], wi[1]
        va, wa, vb_, wb_ = vi[n1 - 1], wi[n1 - 1], vi[n1 - 2], wi[n1 - 2]
        vb_old = rate[i] * t_star
        vb_new = rate[i] * (t_star + dt)
        jump = (vb_new - vb_old) * inv_c
        woi[0] = w0 + (nu * (w1 - w0) + r * (v1 - v0) - jump)
        woi[n1 - 1] = wa + (nu * (wb_ - wa) - r * (vb_ - va) + jump)
        voi[0] = vb_new
        voi[n1 - 1] = vb_new


@njit(cache=True)
def advance(v, w, T, n0, n, dt, ds, rate, c_reg, S0, n_tension, limit, n_pull, Ts, first_neg):  # pragma: no cover
    """Steps n0 -> n0 + n (t* = step dt). Ts[i]: T* after step i; first_neg[k]: first i at which the
    pull on inner support k + 1 of the first n_pull rows is negative (-1: never).
    Returns (steps done, status): UNSTABLE before a step whose c dt/ds > limit, NONFINITE after one.
    The steps alternate between (v, w) and a second pair of arrays (`step_into`); the state ends in
    (v, w) however the call returns."""
    buf = np.empty(v.shape[0])
    ds_min = ds.min()
    a, b = v, w
    x, y = np.empty_like(v), np.empty_like(w)
    done, status = n, OK
    for i in range(n):
        c = math.sqrt(T) if T > 0.0 else 0.0
        if c * dt / ds_min > limit * (1.0 + 1e-12):
            done, status = i, UNSTABLE
            break
        step_into(a, b, x, y, T, (n0 + i) * dt, dt, ds, rate, c_reg)
        a, b, x, y = x, y, a, b
        T = tension(b, ds, S0, n_tension, buf)
        Ts[i] = T
        if not math.isfinite(T):
            done, status = i, NONFINITE
            break
        Tp = max(T, 0.0)
        for k in range(n_pull - 1):
            if first_neg[k] < 0 and Tp * (b[k, b.shape[1] - 1] - b[k + 1, 0]) < 0.0:
                first_neg[k] = i
    if a is not v:  # an odd number of steps: the state is in the second pair
        v[:] = a
        w[:] = b
    return done, status
