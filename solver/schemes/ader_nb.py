"""Compiled (numba) kernels of the ADER schemes (`ader.py`, `ader_core.py`, `reconstruct.py`; thesis
section 4.3): reconstruction (fixed stencil or ENO, eq 4.35), the Cauchy-Kovalevskaya predictor with the
tension law's time derivatives (MODEL.md section 5), Godunov fluxes at the Gauss times, characteristic
span ends (eqs 4.46-4.62), the tension integral, and a driver that runs many steps in one call.

Arrays: averages (rows, n); coefficients (rows, n, m) in the local coordinate x in [-1/2, 1/2];
predictor terms (m, rows, n, m) with the time-derivative order first. Tables that numpy computes
(stencil matrices, powers of the Gauss points, taus^k / k!) come in as arguments, so both versions
use the same numbers; only the order of some sums differs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.schemes.upwind_nb import NONFINITE, OK, UNSTABLE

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
    combs, PQ, wq, taus, tpk, fact, tpow, wt, pR, pL = tabs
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
                total = 0.0
                for a in range(k // 2 + 1):
                    weight = combs[k, a] if 2 * a == k else combs[k, a] * 2.0
                    total += weight * _pair_integral(Wq[a], Wq[k - a], wq, ds)
                Tk[k] = total / (2.0 * n_tension)
        if k == m - 1:
            break
        for i in range(rows):  # V[k+1] = sum_j C(k, j) T^(j) d/ds W[k-j];  W[k+1] = d/ds V[k]
            for c in range(n):
                for d in range(m - 1):
                    acc = 0.0
                    for j in range(k + 1):
                        if Tk[j] != 0.0:
                            acc += combs[k, j] * Tk[j] * (W[k - j, i, c, d + 1] * dd[i, d])
                    V[k + 1, i, c, d] = acc
                    W[k + 1, i, c, d] = V[k, i, c, d + 1] * dd[i, d]
                V[k + 1, i, c, m - 1] = 0.0
                W[k + 1, i, c, m - 1] = 0.0
    flux_update(v, w, V, W, Tk, t_star, dt, ds, rate, tabs, tr, False, _NO_S, _NO_RULE)


@njit(cache=True)
def flux_update(v, w, V, W, Tk, t_star, dt, ds, rate, tabs, tr, src, S, rule):  # pragma: no cover - compiled
    """The corrector of an ADER step in place: T(tau) at the Gauss times from T^(k), the predictor's face
    traces, Godunov fluxes, characteristic span ends with v = rate t, the finite-volume update; with
    src, plus dt times the space-time average of the source values S (rows, n, m, m) (rule: weights)."""
    combs, PQ, wq, taus, tpk, fact, tpow, wt, pR, pL = tabs
    rows, n = v.shape
    m = V.shape[3]
    ng = taus.shape[0]
    Tg = np.empty(ng)
    cg = np.empty(ng)
    for g in range(ng):
        acc = 0.0
        for k in range(m):
            acc += Tk[k] * tpk[k, g] / fact[k]
        Tg[g] = max(acc, 0.0)
        cg[g] = math.sqrt(Tg[g])
    xs = np.empty((4, m))
    # tr: v right, w right, v left, w left traces of every cell at the Gauss times
    Fv = np.empty(n + 1)
    Fw = np.empty(n + 1)
    b = np.empty(ng)
    for i in range(rows):
        lam = dt / ds[i]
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
                vl, wl, vr, wr = tr[0, f - 1, g], tr[1, f - 1, g], tr[2, f, g], tr[3, f, g]
                av += (-Tg[g] * 0.5 * (wl + wr) - 0.5 * cg[g] * (vr - vl)) * wt[g]
                aw += (-0.5 * (vl + vr) - 0.5 * cg[g] * (wr - wl)) * wt[g]
            Fv[f], Fw[f] = av, aw
        a0 = 0.0
        a1 = 0.0
        for g in range(ng):
            a0 += (-Tg[g] * tr[3, 0, g] - cg[g] * (tr[2, 0, g] - b[g])) * wt[g]
            a1 += (-Tg[g] * tr[1, n - 1, g] - cg[g] * (b[g] - tr[0, n - 1, g])) * wt[g]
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


@njit(cache=True)
def advance(v, w, cv, cw, starts, eno, C, T, n0, n, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, Ts, first_neg):  # noqa: E501  # pragma: no cover
    """Steps n0 -> n0 + n with the tension law; cv, cw hold the current state's coefficients on entry
    and on return. Same outputs and status codes as `upwind_nb.advance`."""
    PQ, wq, pR, pL = tabs[1], tabs[2], tabs[8], tabs[9]
    buf = np.empty(v.shape[0])
    m = cv.shape[2]
    V, W, Wq, tr = scratch(v.shape[0], v.shape[1], m)
    ds_min = ds.min()
    for i in range(n):
        c = math.sqrt(T) if T > 0.0 else 0.0
        if c * dt / ds_min > limit * (1.0 + 1e-12):
            return i, UNSTABLE
        step_into(v, w, cv, cw, T, (n0 + i) * dt, dt, ds, rate, True, n_tension, tabs, V, W, Wq, tr)
        coefficients(v, starts, eno, C, cv)
        coefficients(w, starts, eno, C, cw)
        w2_per_span(cw, PQ, wq, ds, buf)
        T = S0 + buf.sum() / (2.0 * n_tension)
        Ts[i] = T
        if not math.isfinite(T):
            return i, NONFINITE
        Tp = max(T, 0.0)
        for k in range(n_pull - 1):
            if first_neg[k] < 0:
                right = 0.0
                left = 0.0
                for d in range(m):
                    right += cw[k, cw.shape[1] - 1, d] * pR[d]
                    left += cw[k + 1, 0, d] * pL[d]
                if Tp * (right - left) < 0.0:
                    first_neg[k] = i
    return n, OK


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
