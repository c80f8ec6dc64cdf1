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
`ader_nb.step_into` / `ader_nb.advance` to round-off (`tests/test_ader_fast.py`): only the order of the
sums differs. ds is one value per row (spans of different lengths), Lambda a float.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.schemes.ader_nb import coefficients
from solver.schemes.upwind_nb import NONFINITE, OK, UNSTABLE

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
def _face_weights(TM, C, Tg, cg, wt, G, Gb):  # pragma: no cover - compiled
    """The time-averaged face fluxes as weights on cell averages, from the trace map TM.

    G[out, comp, o]: interior face f (cells f - 1 and f both centred, r = 1), flux out (0: F_v, 1: F_w)
    per unit average of component comp in cell f - 2 + o, o = 0..3.
    Gb[e, out, comp, o]: the faces next to the span ends, on the averages of the end stencil (cells
    o = 0..2 at s = 0, n - 3 + o at s = 1): e = 0 face 0 (F_v without the boundary-data term), 1 face 1,
    2 face n - 1, 3 face n (F_v without the boundary-data term)."""
    m = M
    ng = Tg.shape[0]
    G[:] = 0.0
    Gb[:] = 0.0
    for comp in range(2):
        for d in range(m):
            # flux per unit coefficient d of component comp: left cell of a face (its right traces 0, 1),
            # right cell (left traces 2, 3), the cell at s = 0 (left traces), the cell at s = 1 (right traces)
            fvL = fwL = fvR = fwR = f0 = f1 = 0.0
            for g in range(ng):
                vl, wl = TM[comp, d, 0, g], TM[comp, d, 1, g]
                vr, wr = TM[comp, d, 2, g], TM[comp, d, 3, g]
                fvL += (-Tg[g] * 0.5 * wl + 0.5 * cg[g] * vl) * wt[g]
                fwL += (-0.5 * vl + 0.5 * cg[g] * wl) * wt[g]
                fvR += (-Tg[g] * 0.5 * wr - 0.5 * cg[g] * vr) * wt[g]
                fwR += (-0.5 * vr - 0.5 * cg[g] * wr) * wt[g]
                f0 += (-Tg[g] * wr - cg[g] * vr) * wt[g]
                f1 += (-Tg[g] * wl + cg[g] * vl) * wt[g]
            for o in range(m):
                c0, c1, c2 = C[0, d, o], C[1, d, o], C[2, d, o]
                G[0, comp, o] += fvL * c1  # left cell f - 1: averages f - 2 + o
                G[1, comp, o] += fwL * c1
                G[0, comp, o + 1] += fvR * c1  # right cell f: averages f - 1 + o
                G[1, comp, o + 1] += fwR * c1
                Gb[0, 0, comp, o] += f0 * c0  # cell 0 (r = 0)
                Gb[1, 0, comp, o] += fvL * c0 + fvR * c1  # cells 0 (r = 0) | 1 (r = 1)
                Gb[1, 1, comp, o] += fwL * c0 + fwR * c1
                Gb[2, 0, comp, o] += fvL * c1 + fvR * c2  # cells n - 2 (r = 1) | n - 1 (r = 2)
                Gb[2, 1, comp, o] += fwL * c1 + fwR * c2
                Gb[3, 0, comp, o] += f1 * c2  # cell n - 1 (r = 2)


@njit(cache=True)
def _lane_sum(x, n):  # pragma: no cover - compiled
    """sum of x[:n] in 8 interleaved partial sums (vectorises without fastmath; a fixed order)."""
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    nb = n // 8
    for jb in range(nb):
        j = 8 * jb
        a0 += x[j]
        a1 += x[j + 1]
        a2 += x[j + 2]
        a3 += x[j + 3]
        a4 += x[j + 4]
        a5 += x[j + 5]
        a6 += x[j + 6]
        a7 += x[j + 7]
    for j in range(8 * nb, n):
        a0 += x[j]
    return ((a0 + a1) + (a2 + a3)) + ((a4 + a5) + (a6 + a7))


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
def tension(S, ds, S0, n_tension):  # pragma: no cover - compiled
    """T* = S0 + (1/(2 Lambda)) sum over rows of ds ww."""
    total = 0.0
    for i in range(S.shape[0]):
        total += ds[i] * S[i, 0]
    return S0 + total / (2.0 * n_tension)


@njit(cache=True)
def scratch(rows, n):  # pragma: no cover - compiled
    """Work arrays of `step_into`: per-row sums S, trace map TM, face weights G and Gb, fluxes Fv and Fw,
    sm (T^(k), T and c at the Gauss times), per-cell terms t."""
    return (np.zeros((rows, 4)), np.empty((2, M, 4, M)), np.empty((2, 2, 4)), np.empty((4, 2, 2, M)),
            np.empty(n + 1), np.empty(n + 1), np.empty(3 * M), np.empty((4, n)))  # fmt: skip


@njit(cache=True)
def step_into(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, C, S, TM, G, Gb, Fv, Fw, sm):  # noqa: E501  # pragma: no cover
    """One ADER-3 step in place; S holds the sums of the current state (`sums`) when law and T > 0."""
    taus, tpk, fact, wt = tabs[3], tabs[4], tabs[5], tabs[7]
    rows, n = v.shape
    m = M
    ng = taus.shape[0]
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
    kc = kct = kw = kwt = 0.0  # sums over the Gauss times of c wt, c tau wt, wt, tau wt (boundary data)
    for g in range(ng):
        acc = 0.0
        for k in range(m):
            acc += Tk[k] * tpk[k, g] / fact[k]
        Tg[g] = max(acc, 0.0)
        cg[g] = math.sqrt(Tg[g])
        kc += cg[g] * wt[g]
        kct += cg[g] * taus[g] * wt[g]
        kw += wt[g]
        kwt += taus[g] * wt[g]
    ds_map = -1.0
    for i in range(rows):
        h = ds[i]
        if h != ds_map:  # the linear maps depend on the cell size
            _trace_map(Tk, h, tabs, TM)
            _face_weights(TM, C, Tg, cg, wt, G, Gb)
            ds_map = h
        vi, wi = v[i], w[i]
        # interior faces f = 2..n-2: cells f-1 and f both centred
        p0, p1, p2, p3 = G[0, 0, 0], G[0, 0, 1], G[0, 0, 2], G[0, 0, 3]
        q0, q1, q2, q3 = G[0, 1, 0], G[0, 1, 1], G[0, 1, 2], G[0, 1, 3]
        r0, r1, r2, r3 = G[1, 0, 0], G[1, 0, 1], G[1, 0, 2], G[1, 0, 3]
        s0, s1, s2, s3 = G[1, 1, 0], G[1, 1, 1], G[1, 1, 2], G[1, 1, 3]
        for j in range(n - 3):  # face f = j + 2 (indices from j: non-negative, so the loop vectorises)
            va, vb, vc, vd = vi[j], vi[j + 1], vi[j + 2], vi[j + 3]
            wa, wb, wc, wd = wi[j], wi[j + 1], wi[j + 2], wi[j + 3]
            Fv[j + 2] = (p0 * va + p1 * vb + p2 * vc + p3 * vd) + (q0 * wa + q1 * wb + q2 * wc + q3 * wd)
            Fw[j + 2] = (r0 * va + r1 * vb + r2 * vc + r3 * vd) + (s0 * wa + s1 * wb + s2 * wc + s3 * wd)
        # faces 0, 1 (averages 0..2) and n-1, n (averages n-3..n-1)
        f0 = f1v = f1w = fn1v = fn1w = fn = 0.0
        for o in range(m):
            va, wa, vz, wz = vi[o], wi[o], vi[n - 3 + o], wi[n - 3 + o]
            f0 += Gb[0, 0, 0, o] * va + Gb[0, 0, 1, o] * wa
            f1v += Gb[1, 0, 0, o] * va + Gb[1, 0, 1, o] * wa
            f1w += Gb[1, 1, 0, o] * va + Gb[1, 1, 1, o] * wa
            fn1v += Gb[2, 0, 0, o] * vz + Gb[2, 0, 1, o] * wz
            fn1w += Gb[2, 1, 0, o] * vz + Gb[2, 1, 1, o] * wz
            fn += Gb[3, 0, 0, o] * vz + Gb[3, 0, 1, o] * wz
        # span ends: v = b(tau) = rate (t* + tau); F_v gets +- int c b, F_w = -int b
        cb = rate[i] * (t_star * kc + kct)
        fwb = rate[i] * (t_star * kw + kwt)
        Fv[0], Fw[0] = f0 + cb, -fwb
        Fv[1], Fw[1] = f1v, f1w
        Fv[n - 1], Fw[n - 1] = fn1v, fn1w
        Fv[n], Fw[n] = fn - cb, -fwb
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


@njit(cache=True)
def advance(v, w, cv, cw, C, T, n0, n, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, Ts, first_neg):  # noqa: E501  # pragma: no cover
    """Steps n0 -> n0 + n with the tension law, as `ader_nb.advance` (same outputs and status codes);
    cv, cw get the coefficients of the final state."""
    pR, pL = tabs[8], tabs[9]
    rows, nc = v.shape
    m = M
    S, TM, G, Gb, Fv, Fw, sm, t = scratch(rows, nc)
    sums(v, w, C, t, S)
    ds_min = ds.min()
    starts = np.empty(nc, dtype=np.int64)
    for c in range(nc):
        starts[c] = min(max(c - 1, 0), nc - m)
    eR = np.zeros(m)  # w at s = 1 (cell n - 1, r = 2) and s = 0 (cell 0, r = 0) as weights on the averages
    eL = np.zeros(m)
    for o in range(m):
        for d in range(m):
            eR[o] += C[2, d, o] * pR[d]
            eL[o] += C[0, d, o] * pL[d]
    done = n
    status = OK
    for i in range(n):
        c = math.sqrt(T) if T > 0.0 else 0.0
        if c * dt / ds_min > limit * (1.0 + 1e-12):
            done, status = i, UNSTABLE
            break
        step_into(v, w, T, (n0 + i) * dt, dt, ds, rate, True, n_tension, tabs, C, S, TM, G, Gb, Fv, Fw, sm)
        sums(v, w, C, t, S)
        T = tension(S, ds, S0, n_tension)
        Ts[i] = T
        if not math.isfinite(T):
            done, status = i, NONFINITE
            break
        Tp = max(T, 0.0)
        for k in range(n_pull - 1):
            if first_neg[k] < 0:
                right = 0.0
                left = 0.0
                for o in range(m):
                    right += eR[o] * w[k, nc - m + o]
                    left += eL[o] * w[k + 1, o]
                if Tp * (right - left) < 0.0:
                    first_neg[k] = i
    coefficients(v, starts, False, C, cv)
    coefficients(w, starts, False, C, cw)
    return done, status
