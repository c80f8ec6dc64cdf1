"""Compiled (numba) kernels of the ADER schemes (`ader.py`, `ader_core.py`, `reconstruct.py`; thesis
section 4.3): reconstruction (fixed stencil or ENO, eq 4.35), the Cauchy-Kovalevskaya predictor with the
tension law's time derivatives (MODEL.md section 5), Godunov fluxes at the Gauss times, characteristic
span ends (eqs 4.46-4.62; fluxes and span ends from `solver.model.physics_nb`), the tension integral, and the
functions the run driver takes (`run_step`, and `run_nodes` and the end slopes `run_ends` for every ADER kernel).

Arrays: averages (rows, n); coefficients (rows, n, m) in the local coordinate x in [-1/2, 1/2];
predictor terms (m, rows, n, m) with the time-derivative order first. Tables that numpy computes
(stencil matrices, powers of the Gauss points, taus^k / k!) come in as arguments, so both versions
use the same numbers; only the order of some sums differs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.model.physics_nb import end_flux_left, end_flux_right, flux, strip_nodes, strip_slope, tension

#: Placeholders of `flux_update`'s source arguments for a step without sources.
_NO_S = np.zeros((1, 1, 1, 1))
_NO_RULE = np.zeros((1, 1))


@njit(cache=True)
def _eno_starts(u, m, start, diff):  # pragma: no cover - compiled
    n = u.shape[0]
    for c in range(n):
        start[c] = c
        diff[c] = u[c]
    for level in range(1, m):
        size = n - level
        for j in range(size):
            diff[j] = diff[j + 1] - diff[j]
        for c in range(n):
            s = start[c]
            left = diff[min(max(s - 1, 0), size - 1)]
            right = diff[min(max(s, 0), size - 1)]
            can_right = s + level <= n - 1
            if s >= 1 and ((not can_right) or abs(left) < abs(right)):
                start[c] = s - 1


@njit(cache=True)
def coefficients(u, starts, eno, C, out):  # pragma: no cover - compiled
    """Polynomial coefficients of every cell (reconstruct.coefficients); starts unused when eno."""
    rows, n = u.shape
    m = out.shape[2]
    st = np.empty(n, dtype=np.int64)
    diff = np.empty(n)
    for i in range(rows):
        if eno:
            _eno_starts(u[i], m, st, diff)
        else:
            st[:] = starts
        for c in range(n):
            s = st[c]
            r = c - s
            for d in range(m):
                acc = 0.0
                for o in range(m):
                    acc += C[r, d, o] * u[i, s + o]
                out[i, c, d] = acc
    return out


@njit(cache=True)
def _at_gauss(a, PQ, out):  # pragma: no cover - compiled
    """Values (rows, n, g) of the polynomials a at the Gauss points (powers PQ[g, d])."""
    rows, n, m = a.shape
    for i in range(rows):
        for c in range(n):
            for g in range(PQ.shape[0]):
                acc = 0.0
                for d in range(m):
                    acc += a[i, c, d] * PQ[g, d]
                out[i, c, g] = acc


@njit(cache=True)
def tension_derivative(k, Wq, combs, wq, ds, n_tension):  # pragma: no cover - compiled
    """T^(k) = (1/(2 Lambda)) d^k/dt^k sum int w^2 by the Leibniz rule, from the Gauss-point values Wq[0..k]
    of d^j w / dt^j (MODEL.md section 5: the predictor carries the tension's time derivatives)."""
    total = 0.0
    for a in range(k // 2 + 1):
        weight = combs[k, a] if 2 * a == k else combs[k, a] * 2.0
        total += weight * _pair_integral(Wq[a], Wq[k - a], wq, ds)
    return total / (2.0 * n_tension)


@njit(cache=True)
def _pair_integral(f, h, wq, ds):  # pragma: no cover - compiled
    """sum over rows of ds[row] * sum over cells and Gauss points of f h wq (ader_core.cell_integral)."""
    rows, n, ng = f.shape
    total = 0.0
    for i in range(rows):
        acc = 0.0
        for c in range(n):
            for g in range(ng):
                acc += f[i, c, g] * h[i, c, g] * wq[g]
        total += ds[i] * acc
    return total


@njit(cache=True)
def w2_per_span(cw, PQ, wq, ds, out):  # pragma: no cover - compiled
    rows, n, m = cw.shape
    for i in range(rows):
        acc = 0.0
        for c in range(n):
            for g in range(PQ.shape[0]):
                x = 0.0
                for d in range(m):
                    x += cw[i, c, d] * PQ[g, d]
                acc += x * x * wq[g]
        out[i] = ds[i] * acc
    return out


@njit(cache=True)
def scratch(rows, n, m):  # pragma: no cover - compiled
    """Work arrays of `step_into`: predictor terms V, W, their Gauss values, traces."""
    return np.zeros((m, rows, n, m)), np.zeros((m, rows, n, m)), np.empty((m, rows, n, m)), np.empty((4, n, m))


@njit(cache=True)
def step(v, w, cv, cw, T, t_star, dt, ds, rate, law, n_tension, tabs):  # pragma: no cover - compiled
    """One ADER step in place (ader_core.step with the tension law's predictor when law)."""
    rows, n, m = cv.shape
    V, W, Wq, tr = scratch(rows, n, m)
    step_into(v, w, cv, cw, T, t_star, dt, ds, rate, law, n_tension, tabs, V, W, Wq, tr)


@njit(cache=True)
def step_into(v, w, cv, cw, T, t_star, dt, ds, rate, law, n_tension, tabs, V, W, Wq, tr):  # pragma: no cover
    """The predictor with T^(j) / rho of each row (tabs[10] = 1 / rho, docs/ice_shedding.md), then `flux_update`."""
    combs, PQ, wq, taus, tpk, fact, tpow, wt, pR, pL = tabs[:10]
    ir = tabs[10]
    rows, n, m = cv.shape
    Tk = np.zeros(m)
    dd = np.empty((rows, m))  # (d + 1) / ds, the derivative's factors (reconstruct.derivative), divided once
    for i in range(rows):
        for d in range(m):
            dd[i, d] = (d + 1) / ds[i]
    V[0], W[0] = cv, cw
    Tk[0] = max(T, 0.0)
    _at_gauss(W[0], PQ, Wq[0])
    for k in range(m):
        if k >= 1:  # T^(k) from the tension law (Leibniz rule), needs W[0..k]
            _at_gauss(W[k], PQ, Wq[k])
            if law and T > 0.0:
                Tk[k] = tension_derivative(k, Wq, combs, wq, ds, n_tension)
        if k == m - 1:
            break
        for i in range(rows):  # V[k+1] = sum_j C(k, j) T^(j) d/ds W[k-j];  W[k+1] = d/ds V[k]
            for c in range(n):
                for d in range(m - 1):
                    acc = 0.0
                    for j in range(k + 1):
                        if Tk[j] != 0.0:
                            acc += combs[k, j] * Tk[j] * ir[i] * (W[k - j, i, c, d + 1] * dd[i, d])
                    V[k + 1, i, c, d] = acc
                    W[k + 1, i, c, d] = V[k, i, c, d + 1] * dd[i, d]
                V[k + 1, i, c, m - 1] = 0.0
                W[k + 1, i, c, m - 1] = 0.0
    flux_update(v, w, V, W, Tk, t_star, dt, ds, rate, tabs, tr, False, _NO_S, _NO_RULE)


@njit(cache=True)
def flux_update(v, w, V, W, Tk, t_star, dt, ds, rate, tabs, tr, src, S, rule):  # pragma: no cover - compiled
    """The corrector of an ADER step in place: T(tau) at the Gauss times from T^(k), the predictor's face
    traces, Godunov fluxes, characteristic span ends with v = rate t, the finite-volume update; with
    src, plus dt times the space-time average of the source values S (rows, n, m, m) (rule: weights). Row i
    takes T / rho_i and c / sqrt(rho_i) (tabs[10], tabs[11]: 1 / rho and 1 / sqrt(rho) per row)."""
    combs, PQ, wq, taus, tpk, fact, tpow, wt, pR, pL = tabs[:10]
    ir, rs = tabs[10], tabs[11]
    rows, n = v.shape
    m = V.shape[3]
    ng = taus.shape[0]
    Tg = np.empty(ng)
    cg = np.empty(ng)
    gauss_tension(Tk, tpk, fact, Tg, cg)
    xs = np.empty((4, m))
    # tr: v right, w right, v left, w left traces of every cell at the Gauss times
    Fv = np.empty(n + 1)
    Fw = np.empty(n + 1)
    b = np.empty(ng)
    Ti = np.empty(ng)
    ci = np.empty(ng)
    for i in range(rows):
        lam = dt / ds[i]
        for g in range(ng):
            Ti[g] = Tg[g] * ir[i]
            ci[g] = cg[g] * rs[i]
        for c in range(n):
            for k in range(m):  # the four face values of d^k u / dt^k
                x0 = x1 = x2 = x3 = 0.0
                for d in range(m):
                    x0 += V[k, i, c, d] * pR[d]
                    x1 += W[k, i, c, d] * pR[d]
                    x2 += V[k, i, c, d] * pL[d]
                    x3 += W[k, i, c, d] * pL[d]
                xs[0, k], xs[1, k], xs[2, k], xs[3, k] = x0, x1, x2, x3
            for g in range(ng):  # their Taylor series at the Gauss times
                a0 = a1 = a2 = a3 = 0.0
                for k in range(m):
                    t = tpow[k, g]
                    a0 += xs[0, k] * t
                    a1 += xs[1, k] * t
                    a2 += xs[2, k] * t
                    a3 += xs[3, k] * t
                tr[0, c, g], tr[1, c, g], tr[2, c, g], tr[3, c, g] = a0, a1, a2, a3
        vb0 = rate[i] * t_star
        fwb = 0.0
        for g in range(ng):
            b[g] = vb0 + rate[i] * taus[g]
            fwb += b[g] * wt[g]
        for f in range(1, n):
            av = 0.0
            aw = 0.0
            for g in range(ng):
                fv, fw = flux(tr[0, f - 1, g], tr[1, f - 1, g], tr[2, f, g], tr[3, f, g], Ti[g], ci[g])
                av += fv * wt[g]
                aw += fw * wt[g]
            Fv[f], Fw[f] = av, aw
        a0 = 0.0
        a1 = 0.0
        for g in range(ng):
            a0 += end_flux_left(tr[2, 0, g], tr[3, 0, g], b[g], Ti[g], ci[g]) * wt[g]
            a1 += end_flux_right(tr[0, n - 1, g], tr[1, n - 1, g], b[g], Ti[g], ci[g]) * wt[g]
        Fv[0], Fv[n], Fw[0], Fw[n] = a0, a1, -fwb, -fwb
        for c in range(n):
            if src:
                sb = 0.0
                for q in range(m):
                    for j in range(m):
                        sb += S[i, c, q, j] * rule[q, j]
                v[i, c] += dt * sb
            v[i, c] -= lam * (Fv[c + 1] - Fv[c])
            w[i, c] -= lam * (Fw[c + 1] - Fw[c])


@njit(cache=True, inline="always")
def gauss_tension(Tk, tpk, fact, Tg, cg):  # pragma: no cover - compiled
    """T(tau) = sum_k T^(k) tau^k / k! at the Gauss times, clipped at 0 (a predicted T crossing zero inside
    a step is slack there), and c = sqrt(T+) there."""
    m = Tk.shape[0]
    for g in range(Tg.shape[0]):
        acc = 0.0
        for k in range(m):
            acc += Tk[k] * tpk[k, g] / fact[k]
        Tg[g] = max(acc, 0.0)
        cg[g] = math.sqrt(Tg[g])


@njit(cache=True)
def end_data_sums(Tk, tpk, fact, taus, wt, Tg, cg):  # pragma: no cover - compiled
    """`gauss_tension`, then the sums over the Gauss times (weights wt) that the characteristic span ends
    need for the boundary data v = rate (t* + tau): (sum c wt, sum c tau wt, sum wt, sum tau wt)."""
    gauss_tension(Tk, tpk, fact, Tg, cg)
    kc = kct = kw = kwt = 0.0
    for g in range(Tg.shape[0]):
        kc += cg[g] * wt[g]
        kct += cg[g] * taus[g] * wt[g]
        kw += wt[g]
        kwt += taus[g] * wt[g]
    return kc, kct, kw, kwt


# -- the run driver's functions (`solver.run.compiled_loop.run`) ------------------------------------------
# Every ADER kernel's state starts (v, w, cv, cw, ...) and its prm (C, tabs, rate, starts, eno, eR, eL, ds, S0,
# Lambda, ...), so `run_ends` and `run_nodes` serve them all. General kernel (ENO and any stencil): state
# + (V, W, Wq, tr, buf), cv, cw the coefficients of the current state on entry and after every step.
@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """One ADER step with the tension law's predictor, the new coefficients, the new end slopes into w0, w1
    and the new T*: (T*, 0, 0)."""
    v, w, cv, cw, V, W, Wq, tr, buf = state[:9]
    C, tabs, rate, starts, eno, _, _, ds, S0, Lam = prm[:10]
    step_into(v, w, cv, cw, T, t, dt, ds, rate, True, Lam, tabs, V, W, Wq, tr)
    coefficients(v, starts, eno, C, cv)
    coefficients(w, starts, eno, C, cw)
    run_ends(state, prm, w0, w1)
    return tension(S0, w2_per_span(cw, tabs[1], tabs[2], ds, buf).sum(), Lam), 0.0, 0.0


@njit(cache=True, inline="always")
def run_ends(state, prm, w0, w1):  # pragma: no cover - compiled
    """The end slopes w~ at s = 0 and s = 1 of every row that the support pull takes (`cable.end_slopes` of the
    node values `run_nodes` gives): from the averages with the strips' weights (eL, eR, `Ader.strip_weights`) for
    a fixed stencil, from the coefficients cw (kept current by the ENO kernels' steps) for ENO."""
    if prm[4]:
        tabs = prm[1]
        ends_of(state[3], tabs[8], tabs[9], w0, w1)
    else:
        ends_fixed(state[1], prm[5], prm[6], w0, w1)


@njit(cache=True)
def run_nodes(state, prm, t, vn, wn):  # pragma: no cover - compiled
    """Node values of v and w (`Ader.nodes`) from the reconstruction of the averages."""
    v, w, cv, cw = state[:4]
    C, tabs, rate, starts, eno = prm[:5]
    coefficients(v, starts, eno, C, cv)
    coefficients(w, starts, eno, C, cw)
    nodes_of(cv, cw, rate, t, tabs[8], tabs[9], vn, wn)


@njit(cache=True, inline="always")
def ends_of(cw, pR, pL, w0, w1):  # pragma: no cover - compiled
    """The end slopes w~ (`physics_nb.end_slope`) at s = 0 and s = 1 of every row from the coefficients cw
    (rows, n, m), of the node values `nodes` gives (node j the mean of the two one-sided traces, the end nodes
    the one-sided trace): those of the 2K + 1 nodes next to each end into a scratch row, then `strip_slope`."""
    rows, n, m = cw.shape
    K = strip_nodes(n)
    q = 2 * K + 1
    x = np.empty((2, q))
    for i in range(rows):
        for side in range(2):  # 0: nodes 0..2K from s = 0; 1: nodes n - 2K..n, stored in their own order
            first = 0 if side == 0 else n + 1 - q
            for j in range(q):
                node = first + j
                left = 0.0
                right = 0.0
                if node < n:  # the left trace of cell `node`
                    for d in range(m):
                        left += cw[i, node, d] * pL[d]
                if node > 0:  # the right trace of cell `node` - 1
                    for d in range(m):
                        right += cw[i, node - 1, d] * pR[d]
                x[side, j] = left if node == 0 else (right if node == n else 0.5 * (right + left))
        w0[i] = strip_slope(x[0], K, False)
        w1[i] = strip_slope(x[1], K, True)


@njit(cache=True)
def nodes_of(cv, cw, rate, t, pR, pL, vn, wn):  # pragma: no cover - compiled
    """Node values of both components (`Ader.nodes`), v at the span ends the boundary value rate t."""
    nodes(cv, pR, pL, vn)
    nodes(cw, pR, pL, wn)
    n1 = vn.shape[1]
    for i in range(vn.shape[0]):
        vn[i, 0] = rate[i] * t
        vn[i, n1 - 1] = rate[i] * t


@njit(cache=True, inline="always")
def ends_fixed(w, eR, eL, w0, w1):  # pragma: no cover - compiled
    """The end slopes w~ at s = 0 and s = 1 of every row from the averages w (rows, n) of a fixed stencil: eL, eR
    the weights of the first and the last P averages (`Ader.strip_weights`)."""
    rows, n = w.shape
    m = eR.shape[0]
    for i in range(rows):
        a0 = a1 = b0 = b1 = 0.0  # two running sums each: the additions do not wait on each other
        o = 0
        while o + 2 <= m:
            a0 += eL[o] * w[i, o]
            a1 += eL[o + 1] * w[i, o + 1]
            b0 += eR[o] * w[i, n - m + o]
            b1 += eR[o + 1] * w[i, n - m + o + 1]
            o += 2
        if o < m:
            a0 += eL[o] * w[i, o]
            b0 += eR[o] * w[i, n - m + o]
        w0[i] = a0 + a1
        w1[i] = b0 + b1


@njit(cache=True)
def nodes(c, pR, pL, out):  # pragma: no cover - compiled
    """Node values (rows, n + 1) of the reconstruction c (rows, n, m) (`Ader.nodes`): the mean of the
    two one-sided traces at inner nodes, the one-sided trace at the ends."""
    rows, n, m = c.shape
    for i in range(rows):
        prev = 0.0
        for j in range(n):
            left = 0.0
            right = 0.0
            for d in range(m):
                left += c[i, j, d] * pL[d]
                right += c[i, j, d] * pR[d]
            out[i, j] = left if j == 0 else 0.5 * (prev + left)
            prev = right
        out[i, n] = prev
    return out
