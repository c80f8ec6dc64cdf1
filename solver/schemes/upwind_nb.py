"""Compiled (numba) kernels of the upwind scheme (`upwind.Upwind`): the step (eqs 4.10, 4.46-4.51), the
tension integral (eq 3.18 with the exact piecewise-linear w^2 of `cable.w2_segments`), and the three
functions the run driver (`solver.run.compiled_loop.run`) takes: `run_step` (free) or `run_step_forced`
(Strang splitting with the wind and damping kick), `run_nodes`.

Each expression is written in the order of the numpy code, so both round alike; only the sums over
nodes run in a different order (sequential here, pairwise in numpy).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.model.forcing_nb import kick_rho
from solver.model.physics_nb import end_slope, end_value, tension, upwind_end, wave_speed


@njit(cache=True)
def step(v, w, T, t_star, dt, ds, rate, c_reg, Lam):  # pragma: no cover - compiled
    """One step in place (`step_into` and a copy back); ds, rate, c_reg: cell size, boundary rate of v and
    regularising speed per row; Lam: the tension law's Lambda. Every row of the reference mass (rho = 1)."""
    step_rho(v, w, T, t_star, dt, ds, rate, c_reg, Lam, np.ones(v.shape[0]))


@njit(cache=True)
def step_rho(v, w, T, t_star, dt, ds, rate, c_reg, Lam, rs):  # pragma: no cover - compiled
    """`step` with rs = 1 / sqrt(rho) per row (docs/ice_shedding.md)."""
    vo, wo = np.empty_like(v), np.empty_like(w)
    step_into(v, w, vo, wo, T, t_star, dt, ds, rate, c_reg, Lam, rs)
    v[:] = vo
    w[:] = wo


@njit(cache=True)
def w2_per_span(w, ds, out):  # pragma: no cover - compiled
    """integral w^2 per row of the piecewise-linear interpolant (`cable.w2_segments`); ds per row.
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
def tension_rate(v, w, Lam):  # pragma: no cover - compiled
    """dT*/dt = sum_rows int w v_s / Lambda (MODEL.md section 5), exact for the piecewise-linear v and w of
    the nodes: a segment gives (v_{j+1} - v_j) (w_j + w_{j+1}) / 2 (its ds cancels)."""
    rows, n1 = v.shape
    m = n1 - 1
    acc = 0.0
    for i in range(rows):
        vi, wi = v[i], w[i]
        a0 = a1 = a2 = a3 = 0.0  # four running sums (j mod 4), so the additions do not wait on each other
        j = 0
        while j + 4 <= m:
            a0 += (vi[j + 1] - vi[j]) * (wi[j] + wi[j + 1])
            a1 += (vi[j + 2] - vi[j + 1]) * (wi[j + 1] + wi[j + 2])
            a2 += (vi[j + 3] - vi[j + 2]) * (wi[j + 2] + wi[j + 3])
            a3 += (vi[j + 4] - vi[j + 3]) * (wi[j + 3] + wi[j + 4])
            j += 4
        while j < m:
            a0 += (vi[j + 1] - vi[j]) * (wi[j] + wi[j + 1])
            j += 1
        acc += (a0 + a1) + (a2 + a3)
    return 0.5 * acc / Lam


@njit(cache=True)
def step_into(v, w, vo, wo, T, t_star, dt, ds, rate, c_reg, Lam, rs):  # pragma: no cover - compiled
    """One step (eqs 4.10, 4.46-4.51) from (v, w) into (vo, wo) with the tension at mid-step, T* + dt/2 dT*/dt
    (`upwind.Upwind.step`); ds, rate, c_reg, rs: cell size, boundary rate of v, regularising speed and
    1 / sqrt(rho) per row (the row's wave speed is sqrt(T*+) rs). Reading only old values lets the node loop
    vectorise."""
    T = T + 0.5 * dt * tension_rate(v, w, Lam)
    c_all = wave_speed(T)
    rows, n1 = v.shape
    for i in range(rows):
        c = c_all * rs[i]
        nu = c * dt / ds[i]
        r = dt / ds[i]
        cm = max(c, c_reg[i])
        inv_c = c / (cm * cm)
        vi, wi, voi, woi = v[i], w[i], vo[i], wo[i]
        vb_old = rate[i] * t_star
        vb_new = rate[i] * (t_star + dt)
        # the old state's end values (= b^n) become the value the step sees (`end_value`); they are not read again
        vi[0] = vi[n1 - 1] = end_value(vb_old, vb_new, c, c_reg[i])
        for j in range(1, n1 - 1):
            vn, wn, vc, wc, vp, wp = vi[j + 1], wi[j + 1], vi[j], wi[j], vi[j - 1], wi[j - 1]
            voi[j] = vc + (0.5 * nu * (vn - 2.0 * vc + vp) + 0.5 * c * nu * (wn - wp))
            woi[j] = wc + (0.5 * r * (vn - vp) + 0.5 * nu * (wn - 2.0 * wc + wp))
        jump = (vb_new - vb_old) * inv_c
        woi[0] = upwind_end(wi[0], wi[1], vi[0], vi[1], nu, r, jump)
        woi[n1 - 1] = upwind_end(wi[n1 - 1], wi[n1 - 2], -vi[n1 - 1], -vi[n1 - 2], nu, r, -jump)
        voi[0] = vb_new
        voi[n1 - 1] = vb_new


# -- the run driver's functions: state (v, w, vo, wo, buf, cur), prm (ds, rate, c_reg, S0, Lambda, rs, ir) ------
# The steps alternate between (v, w) and (vo, wo) (no copy a step); cur[0] says which pair holds the state
# (0: v, w), and `Upwind.after_run` moves it back into (v, w).
@njit(cache=True, inline="always")
def _pair(state):  # pragma: no cover - compiled
    """(v, w) of the current state, (v, w) of the other pair."""
    if state[5][0] == 0:
        return state[0], state[1], state[2], state[3]
    return state[2], state[3], state[0], state[1]


@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """One step, the new state's end slopes into w0, w1, and its tension: (T*, 0, 0)."""
    ds, rate, c_reg, S0, Lam, rs = prm[:6]
    v, w, vo, wo = _pair(state)
    step_into(v, w, vo, wo, T, t, dt, ds, rate, c_reg, Lam, rs)
    state[5][0] = 1 - state[5][0]
    run_ends(state, prm, w0, w1)
    return tension(S0, w2_per_span(wo, ds, state[4]).sum(), Lam), 0.0, 0.0


@njit(cache=True)
def run_step_forced(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """A forced step by Strang splitting (`Forcing.kick` at the nodes with trapezoid weights, the step,
    `Forcing.kick`; the span ends keep v = vb); state + (dv, wp, ks, b), prm + (N, aero, aprm).
    Returns (T*, work, loss) of the step."""
    dv, wp, ks, b = state[6:]
    rate, ir, N, aero, aprm = prm[1], prm[6], prm[7], prm[8], prm[9]
    rows, n1 = dv.shape
    work = 0.0
    loss = 0.0
    Tn = T
    for half in range(2):
        if half == 1:
            Tn = run_step(state, prm, T, t, dt, w0, w1)[0]  # the kicks change v only: Tn is the new state's T*
        v = _pair(state)[0]
        for r in range(rows):
            b[r] = rate[r] * (t + half * dt)
        wk, ls = kick_rho(v, wp, b, N, 0.5 * dt, aero, aprm, dv, ks, ir)
        work += wk
        loss += ls
        for r in range(rows):
            for j in range(1, n1 - 1):
                v[r, j] += dv[r, j]
    return Tn, work, loss


@njit(cache=True, inline="always")
def run_ends(state, prm, w0, w1):  # pragma: no cover - compiled
    """The end slopes w~ at s = 0 and s = 1 of every row that the support pull takes (`physics_nb.end_slope`:
    the strips' means of the piecewise-linear w of the nodes, `cable.end_slopes`)."""
    w = _pair(state)[1]
    for i in range(w.shape[0]):
        w0[i] = end_slope(w, i, False)
        w1[i] = end_slope(w, i, True)


@njit(cache=True)
def run_nodes(state, prm, t, vn, wn):  # pragma: no cover - compiled
    """(v, w) at the nodes: the state itself."""
    v, w = _pair(state)[:2]
    vn[:] = v
    wn[:] = w
