"""Fast compiled ADER-3 (m = 3, fixed stencil r = 1): the step written as the linear map it is.

With a fixed stencil and T*(tau) given, one ADER step is linear in the cell averages (v, w): the
reconstruction, the Cauchy-Kovalevskaya predictor, the traces at the Gauss times and the Godunov flux are
all linear maps. The nonlinearity of the cable enters only through T^(k), k = 0, 1, 2 (the tension and its
time derivatives from the tension law, `ader_core.predictor`), and those are quadratic forms of the
averages, computed in one pass over the cells. So each step is

1. T^(0..2) from four sums per row over the cells of the current state (below), T(tau) at the Gauss times;
2. per cell size ds (once per step, or again for a row whose ds differs from the previous row's): the
   predictor's traces at the Gauss times for unit polynomial coefficients (`_trace_map`), and from them
   the interior face flux as 16 weights on the averages of the 4 cells u_{f-2..f+1}, and the fluxes at
   the faces 0, 1, n-1, n (one-sided stencils, characteristic span ends) as weights on the 3 end cells
   (`_face_weights`);
3. per row: the interior faces f = 2..n-2 by those weights (a loop that vectorises), the four end faces
   plus the boundary data v = rate (t* + tau) (sums over the Gauss times), the update
   u -= dt/ds (F_{c+1} - F_c);
4. the sums of the new state (`_sums_row`; per-cell terms, then sums in 8 interleaved partial sums, which
   vectorise without fastmath), which also give T* = S0 + (1/(2 Lambda)) sum int w^2.

The sums (per row, over cells, a = coefficients of w, b = those of v in the local x in [-1/2, 1/2]):

    ww = sum int W0^2 dx,  A1 = sum int W0 V0_x dx,  A2 = sum int W0 W0_xx dx,  A3 = sum int V0_x^2 dx,

exact integrals of the degree-2 polynomials (the m Gauss points of `ader_nb` are exact for them too), and

    int w^2 = ds ww,  T' = (1/Lambda) sum A1,  T'' = (1/Lambda) sum (T+ A2 + A3) / ds

(Leibniz rule on the tension law with W1 = V0_s, W2 = T+ W0_ss; ds cancels in T'). Same results as
`ader_nb.step_into` / `ader_nb.run_step` to round-off (`tests/solver/schemes/test_ader_fast.py`): only the order of the
sums differs. ds is one value per row (spans of different lengths), Lambda a float.

Kept for its measured gain (cell-updates/s in the solver, this machine, main before the redesign): 20-22x the
general `ader_nb` kernel (bench/kernels_bench.py --ader-all: 7.5e6 -> 1.48e8 at 2 x 100, 7.7e6 -> 1.7e8 at
100 x 100), and 1.6-2.4x `ader_lin_nb` run for m = 3 with generated loops (1.54e8 / 6.56e7 at 2 x 100,
2.12e8 / 1.07e8 at 100 x 100, 2.73e8 / 1.68e8 at 2 x 1000), the only kernel that meets the 1e8 floor
at 2 x 100."""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.schemes.ader_lin_nb import _face_weights, _lane_sum, tension
from solver.schemes.ader_nb import end_data_sums, run_ends

M = 3  # order: polynomial coefficients per cell, Gauss points in space and time


@njit(cache=True)
def _trace_map(Tk, ds, tabs, TM):  # pragma: no cover - compiled
    """TM[comp, d, t, g]: trace t (0 v right, 1 w right, 2 v left, 3 w left) at Gauss time g of the
    predictor of one cell whose only nonzero polynomial coefficient is a_d = 1 of component comp (0 v,
    1 w), for the given T^(k). The predictor of `ader_nb.step_into` for m = 3, worked out per unit
    coefficient (h0 = 1/ds, h1 = 2/ds the derivative's factors; p = +-1/2 the face; tau^k/k! = tpow[k]):

        v: a_0 -> v = 1;  a_1 -> v = p, w = h0 tau;  a_2 -> v = p^2 + T h1 h0 tau^2/2, w = h1 p tau
        w: a_0 -> w = 1;  a_1 -> v = h0 (T tau + T' tau^2/2), w = p;
           a_2 -> v = h1 p (T tau + T' tau^2/2), w = p^2 + T h1 h0 tau^2/2
    """
    tpow = tabs[6]
    ng = tpow.shape[1]
    h0 = 1.0 / ds
    h1 = 2.0 / ds
    T0, T1 = Tk[0], Tk[1]
    for g in range(ng):
        t1, t2 = tpow[1, g], tpow[2, g]
        q = T0 * h1 * h0 * t2
        tv = T0 * t1 + T1 * t2
        for t in range(4):
            p = 0.5 if t < 2 else -0.5
            jv = 0 if t < 2 else 2  # v trace index on this side; w is jv + 1
            TM[0, 0, jv, g] = 1.0
            TM[0, 0, jv + 1, g] = 0.0
            TM[0, 1, jv, g] = p
            TM[0, 1, jv + 1, g] = h0 * t1
            TM[0, 2, jv, g] = p * p + q
            TM[0, 2, jv + 1, g] = h1 * p * t1
            TM[1, 0, jv, g] = 0.0
            TM[1, 0, jv + 1, g] = 1.0
            TM[1, 1, jv, g] = h0 * tv
            TM[1, 1, jv + 1, g] = p
            TM[1, 2, jv, g] = h1 * p * tv
            TM[1, 2, jv + 1, g] = p * p + q


@njit(cache=True)
def _sums_row(v, w, C, t, out):  # pragma: no cover - compiled
    """out[0..3] = ww, A1, A2, A3 of one row (see the module docstring); t: work array (4, >= n).
    Every reconstruction keeps its cell's average, a0 + a2 / 12 = u_c, so per cell int W0^2 = w_c^2 +
    a1^2 / 12 + a2^2 / 180, int W0 V0_x = b1 w_c + a1 b2 / 6, int W0 W0_xx = 2 a2 w_c, int V0_x^2 =
    b1^2 + b2^2 / 3."""
    n = v.shape[0]
    k3, k6, k12, k180 = 1.0 / 3.0, 1.0 / 6.0, 1.0 / 12.0, 1.0 / 180.0
    for j in range(n - 2):  # centred stencil: cell j + 1 (indices from j keep them non-negative)
        wm, w0, wp = w[j], w[j + 1], w[j + 2]
        vm, v0, vp = v[j], v[j + 1], v[j + 2]
        a1 = 0.5 * (wp - wm)
        a2 = 0.5 * (wp + wm) - w0
        b1 = 0.5 * (vp - vm)
        b2 = 0.5 * (vp + vm) - v0
        t[0, j] = w0 * w0 + a1 * a1 * k12 + a2 * a2 * k180
        t[1, j] = b1 * w0 + a1 * b2 * k6
        t[2, j] = a2 * w0
        t[3, j] = b1 * b1 + b2 * b2 * k3
    ww = _lane_sum(t[0], n - 2)
    A1 = _lane_sum(t[1], n - 2)
    A2 = _lane_sum(t[2], n - 2)
    A3 = _lane_sum(t[3], n - 2)
    for k in range(2):  # the end cells: one-sided stencils
        c = 0 if k == 0 else n - 1
        r = 0 if k == 0 else 2
        s = c - r
        a1 = a2 = b1 = b2 = 0.0
        for o in range(M):
            a1 += C[r, 1, o] * w[s + o]
            a2 += C[r, 2, o] * w[s + o]
            b1 += C[r, 1, o] * v[s + o]
            b2 += C[r, 2, o] * v[s + o]
        w0 = w[c]
        ww += w0 * w0 + a1 * a1 * k12 + a2 * a2 * k180
        A1 += b1 * w0 + a1 * b2 * k6
        A2 += a2 * w0
        A3 += b1 * b1 + b2 * b2 * k3
    out[0], out[1], out[2], out[3] = ww, A1, 2.0 * A2, A3


@njit(cache=True)
def sums(v, w, C, t, S):  # pragma: no cover - compiled
    """S[i, 0..3] = ww, A1, A2, A3 of every row; t: work array (4, cells)."""
    for i in range(v.shape[0]):
        _sums_row(v[i], w[i], C, t, S[i])
    return S


@njit(cache=True)
def scratch(rows, n):  # pragma: no cover - compiled
    """Work arrays of `step_into`: per-row sums S, trace map TM, face weights G and Gb, fluxes Fv and Fw,
    sm (T^(k), T and c at the Gauss times), per-cell terms t."""
    return (np.zeros((rows, 4)), np.empty((2, M, 4, M)), np.empty((2, 2, 4)), np.empty((4, 2, 2, M)),
            np.empty(n + 1), np.empty(n + 1), np.empty(3 * M), np.empty((4, n)))  # fmt: skip


@njit(cache=True)
def faces(vi, wi, G, Gb, m, n, cb, fwb, Fv, Fw):  # pragma: no cover - compiled
    """The face fluxes Fv, Fw (n + 1) of one row of n cell averages (vi, wi) by the linear map: the interior
    faces f = 2..n-2 by the 16 weights G on the averages of cells f-2..f+1 (a loop that vectorises), the
    faces 0, 1, n-1, n by the end weights Gb on the m end cells, plus the boundary data v = b(tau) at the
    span ends: F_v gets +- cb = int c b, F_w = -fwb = -int b (sums over the Gauss times)."""
    p0, p1, p2, p3 = G[0, 0, 0], G[0, 0, 1], G[0, 0, 2], G[0, 0, 3]
    q0, q1, q2, q3 = G[0, 1, 0], G[0, 1, 1], G[0, 1, 2], G[0, 1, 3]
    r0, r1, r2, r3 = G[1, 0, 0], G[1, 0, 1], G[1, 0, 2], G[1, 0, 3]
    s0, s1, s2, s3 = G[1, 1, 0], G[1, 1, 1], G[1, 1, 2], G[1, 1, 3]
    for j in range(n - 3):  # face f = j + 2 (indices from j: non-negative, so the loop vectorises)
        va, vb, vc, vd = vi[j], vi[j + 1], vi[j + 2], vi[j + 3]
        wa, wb, wc, wd = wi[j], wi[j + 1], wi[j + 2], wi[j + 3]
        Fv[j + 2] = (p0 * va + p1 * vb + p2 * vc + p3 * vd) + (q0 * wa + q1 * wb + q2 * wc + q3 * wd)
        Fw[j + 2] = (r0 * va + r1 * vb + r2 * vc + r3 * vd) + (s0 * wa + s1 * wb + s2 * wc + s3 * wd)
    f0 = f1v = f1w = fn1v = fn1w = fn = 0.0
    for o in range(m):
        va, wa, vz, wz = vi[o], wi[o], vi[n - 3 + o], wi[n - 3 + o]
        f0 += Gb[0, 0, 0, o] * va + Gb[0, 0, 1, o] * wa
        f1v += Gb[1, 0, 0, o] * va + Gb[1, 0, 1, o] * wa
        f1w += Gb[1, 1, 0, o] * va + Gb[1, 1, 1, o] * wa
        fn1v += Gb[2, 0, 0, o] * vz + Gb[2, 0, 1, o] * wz
        fn1w += Gb[2, 1, 0, o] * vz + Gb[2, 1, 1, o] * wz
        fn += Gb[3, 0, 0, o] * vz + Gb[3, 0, 1, o] * wz
    Fv[0], Fw[0] = f0 + cb, -fwb
    Fv[1], Fw[1] = f1v, f1w
    Fv[n - 1], Fw[n - 1] = fn1v, fn1w
    Fv[n], Fw[n] = fn - cb, -fwb


@njit(cache=True)
def step_into(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, C, S, TM, G, Gb, Fv, Fw, sm):  # noqa: E501  # pragma: no cover
    """One ADER-3 step in place; S holds the sums of the current state (`sums`) when law and T > 0."""
    taus, tpk, fact, wt = tabs[3], tabs[4], tabs[5], tabs[7]
    rows, n = v.shape
    m = M
    Tk = sm[0:m]
    Tg = sm[m : 2 * m]
    cg = sm[2 * m : 3 * m]
    Tk[0] = max(T, 0.0)
    Tk[1] = 0.0
    Tk[2] = 0.0
    if law and T > 0.0:
        t1 = 0.0
        t2 = 0.0
        for i in range(rows):
            t1 += S[i, 1]
            t2 += (Tk[0] * S[i, 2] + S[i, 3]) / ds[i]
        Tk[1] = t1 / n_tension
        Tk[2] = t2 / n_tension
    kc, kct, kw, kwt = end_data_sums(Tk, tpk, fact, taus, wt, Tg, cg)  # the boundary data's sums
    ds_map = -1.0
    for i in range(rows):
        h = ds[i]
        if h != ds_map:  # the linear maps depend on the cell size
            _trace_map(Tk, h, tabs, TM)
            _face_weights(TM, C, 1, Tg, cg, wt, G, Gb)
            ds_map = h
        vi, wi = v[i], w[i]
        faces(vi, wi, G, Gb, m, n, rate[i] * (t_star * kc + kct), rate[i] * (t_star * kw + kwt), Fv, Fw)
        lam = dt / h
        for c in range(n):
            vi[c] -= lam * (Fv[c + 1] - Fv[c])
            wi[c] -= lam * (Fw[c + 1] - Fw[c])


@njit(cache=True)
def step(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, C):  # pragma: no cover - compiled
    """One step in place (`ader_nb.step` for ader3)."""
    S, TM, G, Gb, Fv, Fw, sm, t = scratch(v.shape[0], v.shape[1])
    if law and T > 0.0:
        sums(v, w, C, t, S)
    step_into(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, C, S, TM, G, Gb, Fv, Fw, sm)


# -- the run driver's step (`solver.run.compiled_loop.run`; nodes: `ader_nb.run_nodes`):
# state (v, w, cv, cw, S, TM, G, Gb, Fv, Fw, sm, t), S the sums of the current state on entry and after every
# step; prm the common ADER prm (`ader_nb.run_step`) ----------------------------------------------------------
@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """One step, the sums of the new state and its T*: (T*, 0, 0)."""
    v, w, _, _, S, TM, G, Gb, Fv, Fw, sm, tt = state
    C, tabs, rate, _, _, _, _, ds, S0, Lam = prm
    step_into(v, w, T, t, dt, ds, rate, True, Lam, tabs, C, S, TM, G, Gb, Fv, Fw, sm)
    sums(v, w, C, tt, S)
    run_ends(state, prm, w0, w1)
    return tension(S, ds, S0, Lam), 0.0, 0.0
