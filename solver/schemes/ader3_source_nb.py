"""Fast compiled forced ADER-3 (m = 3, fixed stencil r = 1) with the sources in the space-time predictor.

The same step as `ader_source_nb.step_into` with src (`ader_source.SourcePredictor`: three Picard passes of
the predictor over the 3 x 3 space-time Gauss points of every cell, the wind and damping source at each,
then the finite-volume update with the space-time Gauss average of the source), rewritten for m = 3 the
way `ader3_nb` rewrites the unforced step:

- the transport part of the predictor is linear in the cell averages once T^(0..2) are known; the face
  fluxes use `ader3_nb`'s per-step weights (`_trace_map`, `_face_weights`);
- the source enters linearly too. With the fits of `ader_source` (interpolation in x and tau at the Gauss
  points, S^(k) its Taylor coefficients in tau), the source's part of the predicted v at the space-time
  point (x_q, tau_j) is sum_j' Bt[j, j'] S[q, j'] with Bt = tau_j fit_t[0, j'] + tau_j^2/2 fit_t[1, j']/dt
  (the space fit returns the values at the same points: PQ fit_x = I), its part of the face traces at
  the Gauss times comes from S^(0), S^(1) (and d/ds S^(0) for w) at the two faces, and its part of
  T'' = (1/Lambda) sum (T+ int w0 w0_ss + int v0_s^2 ...) is (1/Lambda) sum over cells of int W0 dS^(0)/dx dx
  (Leibniz rule: W2 = d/ds V1 = d/ds (T+ W0_s + S^(0))); T^(0), T^(1) and the points' linear part do not
  depend on the source;
- per span (the vertical and the across-line row together, as the force needs both velocities) the three
  Picard passes run over all cells at once, the cells last in every array so the loops vectorise: the
  points' linear part, then per pass the velocities, the forces (`_forces`, one call), the sources and
  their part of the next velocities; the second pass stores each cell's S^(0), S^(1), d/dx S^(0) at the
  faces and the T'' term, the third the space-time average and the power and loss sums. Then T^(2), the
  linear face fluxes plus the source's flux terms, the update. The work arrays are views of one buffer
  allocated once a run (`step_scratch`); a view per cell inside the loops would cost reference
  counting, so they index plainly.

The aerodynamic force is `physics_nb.forces` (the one compiled force, which every kernel calls). Results
agree with `ader_source_nb.run_step` (PREDICTOR) and the numpy `Ader.step_forced` to round-off, ~1e-14
relative over hundreds of steps (tests/solver/schemes/test_ader3_forced_fast.py). Rows: 2N (N vertical, then
N across-line), one cell size and boundary rate per row, Lambda (n_tension) a float.

Kept for its measured gain (bench/sweep_bench.py --step, gallop-thesis-10ms at 2 spans x 40 cells, main before
the redesign): 50.7 us a step against 422.7 us for the general `ader_source_nb` step, 8.3x.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from solver.model.physics_nb import damping, forces
from solver.schemes.ader3_nb import _trace_map, faces, sums, tension
from solver.schemes.ader_lin_nb import _face_weights
from solver.schemes.ader_nb import end_data_sums, run_ends

M = 3


@lru_cache(maxsize=16)
def tables(dt: float) -> np.ndarray:
    """ft (15, 3) for time step dt: rows 0-2 Bt[j, :] (the source's part of v at time point j from S at
    the time points j'), 3 fit_t[0] and 4 fit_t[1] / dt (S^(0), S^(1) from the time values), 5, 6 the
    extrapolation of the space fit to the right and left faces, 7, 8 its x-derivative there, 9, 10 the
    coefficients of x and x^2 of the space fit, 11-13 the space-time Gauss rule rule[q, :], 14 the Gauss
    times tau_j."""
    from solver.schemes import ader_core, ader_source

    fit_x, fit_t = ader_source._fits(M)
    x, wq = ader_core.gauss(M)
    taus = x * dt
    ft = np.zeros((15, M))
    for j in range(M):
        ft[j] = taus[j] * fit_t[0] + (taus[j] ** 2 / 2.0) * (fit_t[1] / dt)
    ft[3] = fit_t[0]
    ft[4] = fit_t[1] / dt
    for row, p in ((5, 0.5), (6, -0.5)):
        ft[row] = sum(p**d * fit_x[d] for d in range(M))
        ft[row + 2] = sum(d * p ** (d - 1) * fit_x[d] for d in range(1, M))
    ft[9] = fit_x[1]
    ft[10] = fit_x[2]
    ft[11:14] = wq[:, None] * wq[None, :]
    ft[14] = taus
    return ft


@njit(cache=True)
def _coefs(u, row, C, k0, k1, k2, out):  # pragma: no cover - compiled
    """out[j, c] = coefficient k_j of x^k_j of the reconstruction of u[row] in cell c (r = 1 inside, one-sided
    stencils in the end cells; `ader_nb.coefficients`)."""
    n = u.shape[1]
    for j, d in enumerate((k0, k1, k2)):
        c0, c1, c2 = C[1, d, 0], C[1, d, 1], C[1, d, 2]
        for c in range(1, n - 1):
            out[j, c] = c0 * u[row, c - 1] + c1 * u[row, c] + c2 * u[row, c + 1]
        out[j, 0] = C[0, d, 0] * u[row, 0] + C[0, d, 1] * u[row, 1] + C[0, d, 2] * u[row, 2]
        out[j, n - 1] = C[2, d, 0] * u[row, n - 3] + C[2, d, 1] * u[row, n - 2] + C[2, d, 2] * u[row, n - 1]


@njit(cache=True)
def _span_sources(v, w, i, N, ds, rate, t_star, T0, T1, tabs, C, ft, aero, prm, Q, P, K, AS):  # noqa: E501  # pragma: no cover
    """The three Picard passes on every cell of span i (rows i vertical, N + i across): stores in Q[row, :, c]
    the cell's source data (0 space-time average, 1, 2 S^(0) at the right / left face, 3, 4 S^(1) there,
    5, 6 dS^(0)/dx there); returns (power, loss, E): the span's Gauss sums (times ds) of the dynamic
    force's power and of the damping loss, and E = sum over both rows and the cells of int W0 dS^(0)/dx dx.
    Scratch, the cells last (the loops over cells vectorise), the point (q, j) of a cell at g = 3 q + j;
    for k = 0 (vertical row), 1 (across): P[k] (9, n) the linear predictor minus the end data, P[2 + k]
    the velocity, P[4 + k] the force, then the source, P[6 + k] the source's part of the velocity;
    K[k] (12, n): 0-2 v's coefficients, 3, 4 w's of x and x^2, 6, 7 S^(0)'s, 8, 9 V1's, 10, 11 V2's;
    AS (2, 18 n) `_forces`' scratch."""
    c_star = prm[5]
    n = v.shape[1]
    tpow = tabs[6]
    PQ = tabs[1]
    for k in range(2):  # the linear predictor of both rows at the 3 x 3 points, minus the end data
        row = i if k == 0 else N + i
        h = ds[row]
        rt = rate[row]
        Kk = K[k]
        _coefs(v, row, C, 0, 1, 2, Kk[0:3])
        _coefs(w, row, C, 1, 2, 2, Kk[3:6])
        for c in range(n):  # V1 = T0 W0_s, V2 = T0 W1_s + T1 W0_s (W1 = V0_s), coefficients in the local x
            a1, a2, b2 = Kk[3, c], Kk[4, c], Kk[2, c]
            Kk[8, c] = T0 * (a1 / h)
            Kk[9, c] = T0 * (2.0 * a2 / h)
            Kk[10, c] = T0 * ((2.0 * b2 / h) / h) + T1 * (a1 / h)
            Kk[11, c] = T1 * (2.0 * a2 / h)
        for q in range(M):
            x1, x2 = PQ[q, 1], PQ[q, 2]
            for j in range(M):
                g = 3 * q + j
                t1, t2 = tpow[1, j], tpow[2, j]
                bt = rt * (t_star + ft[14, j])
                for c in range(n):
                    p0 = Kk[0, c] + Kk[1, c] * x1 + Kk[2, c] * x2
                    p1 = Kk[8, c] + Kk[9, c] * x1
                    p2 = Kk[10, c] + Kk[11, c] * x1
                    P[k, g, c] = (p0 + p1 * t1 + p2 * t2) - bt
                    P[6 + k, g, c] = 0.0
    Zf, Yf, FZf, FYf = P[2].ravel(), P[3].ravel(), P[4].ravel(), P[5].ravel()
    Af, SPf = AS[0], AS[1]
    power = 0.0
    loss = 0.0
    E = 0.0
    for p in range(M):
        for k in range(2):
            for g in range(9):
                for c in range(n):
                    P[2 + k, g, c] = P[k, g, c] + P[6 + k, g, c]
        forces(Yf, Zf, FYf, FZf, Af, SPf, aero, prm)
        if p == M - 1:  # the power of the dynamic force and the damping loss
            for q in range(M):
                for j in range(M):
                    g = 3 * q + j
                    pw = 0.0
                    ls = 0.0
                    for c in range(n):
                        z, y, fz, fy = P[2, g, c], P[3, g, c], P[4, g, c], P[5, g, c]
                        dy, dz = damping(y, c_star), damping(z, c_star)
                        pw += fy * y + fz * z
                        ls += -(dy * y + dz * z)
                    power += pw * ft[11 + q, j]
                    loss += ls * ft[11 + q, j]
        for k in range(2):  # the sources S = f - c* u_t (over the forces)
            for g in range(9):
                for c in range(n):
                    P[4 + k, g, c] = P[4 + k, g, c] + damping(P[2 + k, g, c], c_star)
        for k in range(2):
            row = i if k == 0 else N + i
            S = P[4 + k]
            if p < M - 1:  # the source's part of the velocity at the points for the next pass
                Cr = P[6 + k]
                for q in range(M):
                    for j in range(M):
                        u0, u1, u2 = ft[j, 0], ft[j, 1], ft[j, 2]
                        for c in range(n):
                            Cr[3 * q + j, c] = u0 * S[3 * q, c] + u1 * S[3 * q + 1, c] + u2 * S[3 * q + 2, c]
            if p == M - 2:  # S^(0), S^(1) of this pass's fit: the final predictor's source terms
                Qr = Q[row]
                for o in range(1, 7):
                    for c in range(n):
                        Qr[o, c] = 0.0
                Kk = K[k]
                for c in range(n):
                    Kk[6, c] = 0.0
                    Kk[7, c] = 0.0
                for q in range(M):
                    g0, g1, g2 = ft[3, 0], ft[3, 1], ft[3, 2]
                    h0, h1, h2 = ft[4, 0], ft[4, 1], ft[4, 2]
                    er, el, s1, s2, xr, xl = ft[5, q], ft[6, q], ft[9, q], ft[10, q], ft[7, q], ft[8, q]
                    for c in range(n):
                        A0 = S[3 * q, c] * g0 + S[3 * q + 1, c] * g1 + S[3 * q + 2, c] * g2
                        A1 = S[3 * q, c] * h0 + S[3 * q + 1, c] * h1 + S[3 * q + 2, c] * h2
                        Qr[1, c] += er * A0
                        Qr[2, c] += el * A0
                        Qr[3, c] += er * A1
                        Qr[4, c] += el * A1
                        Qr[5, c] += xr * A0
                        Qr[6, c] += xl * A0
                        Kk[6, c] += s1 * A0  # S^(0)'s coefficients of x and x^2
                        Kk[7, c] += s2 * A0
                e = 0.0
                for c in range(n):  # int W0 dS^(0)/dx dx = s1 w_c + a1 s2 / 6
                    e += Kk[6, c] * w[row, c] + Kk[3, c] * Kk[7, c] / 6.0
                E += e
            if p == M - 1:  # the space-time average for the update
                for c in range(n):
                    sb = 0.0
                    for q in range(M):
                        for j in range(M):
                            sb += S[3 * q + j, c] * ft[11 + q, j]
                    Q[row, 0, c] = sb
    return ds[i] * power, ds[i] * loss, E


@njit(cache=True)
def step_into(v, w, T, t_star, dt, ds, rate, n_tension, tabs, C, ft, N, aero, prm, sc):  # noqa: E501  # pragma: no cover
    """One forced ADER-3 step in place; sc = `step_scratch` (S, TM, G, Gb, Fv, Fw, sm, t, Q, P, K, AS), S the
    sums of the current state (`ader3_nb.sums`). Returns (work, loss) of the step."""
    S, TM, G, Gb, Fv, Fw, sm, _, Q, P, K, AS = sc
    taus, tpk, fact, tpow, wt = tabs[3], tabs[4], tabs[5], tabs[6], tabs[7]
    rows, n = v.shape
    m = M
    ng = taus.shape[0]
    Tk = sm[0:m]
    Tg = sm[m : 2 * m]
    cg = sm[2 * m : 3 * m]
    Tk[0] = max(T, 0.0)
    Tk[1] = 0.0
    Tk[2] = 0.0
    t2 = 0.0
    if T > 0.0:
        t1 = 0.0
        for i in range(rows):
            t1 += S[i, 1]
            t2 += (Tk[0] * S[i, 2] + S[i, 3]) / ds[i]
        Tk[1] = t1 / n_tension
    work = 0.0
    loss = 0.0
    E = 0.0
    for i in range(N):
        pw, ls, e = _span_sources(v, w, i, N, ds, rate, t_star, Tk[0], Tk[1], tabs, C, ft, aero, prm, Q, P, K, AS)
        work += pw
        loss += ls
        E += e
    if T > 0.0:
        Tk[2] = (t2 + E) / n_tension
    kc, kct, kw, kwt = end_data_sums(Tk, tpk, fact, taus, wt, Tg, cg)  # the boundary data's sums
    ka = kb1 = kb2 = kc1 = kc2 = 0.0  # source terms: sums of wt T tau^2/2, wt c tau, wt c tau^2/2, wt tau, ...
    for g in range(ng):
        ka += wt[g] * Tg[g] * tpow[2, g]
        kb1 += wt[g] * cg[g] * tpow[1, g]
        kb2 += wt[g] * cg[g] * tpow[2, g]
        kc1 += wt[g] * tpow[1, g]
        kc2 += wt[g] * tpow[2, g]
    ds_map = -1.0
    for i in range(rows):
        h = ds[i]
        if h != ds_map:
            _trace_map(Tk, h, tabs, TM)
            _face_weights(TM, C, 1, Tg, cg, wt, G, Gb)
            ds_map = h
        vi, wi = v[i], w[i]
        faces(vi, wi, G, Gb, m, n, rate[i] * (t_star * kc + kct), rate[i] * (t_star * kw + kwt), Fv, Fw)
        # the source's flux terms: cell c as the left state of face c + 1 (its right traces) and as the
        # right state of face c (its left traces); at the span ends F_v = -T w - c (v - b) takes twice the
        # one-sided term, F_w = -b none
        hinv = 1.0 / h
        Qi = Q[i]
        for f in range(1, n):  # interior face f: cell f - 1 left of it (right traces), cell f right (left ones)
            s0r, s1r, sxr = Qi[1, f - 1], Qi[3, f - 1], Qi[5, f - 1] * hinv
            s0l, s1l, sxl = Qi[2, f], Qi[4, f], Qi[6, f] * hinv
            left_v = -0.5 * ka * sxr + 0.5 * (kb1 * s0r + kb2 * s1r)
            left_w = -0.5 * (kc1 * s0r + kc2 * s1r) + 0.5 * kb2 * sxr
            right_v = -0.5 * ka * sxl - 0.5 * (kb1 * s0l + kb2 * s1l)
            right_w = -0.5 * (kc1 * s0l + kc2 * s1l) - 0.5 * kb2 * sxl
            Fv[f] += left_v + right_v
            Fw[f] += left_w + right_w
        # span ends: F_v = -T w - c (v - b) takes twice the one-sided term, F_w = -b none
        Fv[0] += 2.0 * (-0.5 * ka * (Qi[6, 0] * hinv) - 0.5 * (kb1 * Qi[2, 0] + kb2 * Qi[4, 0]))
        Fv[n] += 2.0 * (-0.5 * ka * (Qi[5, n - 1] * hinv) + 0.5 * (kb1 * Qi[1, n - 1] + kb2 * Qi[3, n - 1]))
        lam = dt / h
        for c in range(n):
            vi[c] += dt * Qi[0, c]
            vi[c] -= lam * (Fv[c + 1] - Fv[c])
            wi[c] -= lam * (Fw[c + 1] - Fw[c])
    return work * dt, loss * dt


@njit(cache=True, inline="always")
def _take(buf, o, shape):  # pragma: no cover - compiled
    """(a view of buf[o:] with that shape, the offset after it)."""
    size = 1
    for x in shape:
        size *= x
    return buf[o : o + size].reshape(shape), o + size


@njit(cache=True)
def step_scratch(rows, n):  # pragma: no cover - compiled
    """The work arrays of `step_into`, views of one buffer (every entry is written before it is read): those
    of `ader3_nb.scratch` (S, TM, G, Gb, Fv, Fw, sm, t), the cells' source data Q (rows, 7, n) and P, K, AS
    of `_span_sources`."""
    g = M * M
    sizes = rows * 4 + 2 * M * 4 * M + 16 + 16 * M + 2 * (n + 1) + 3 * M + 4 * n + rows * 7 * n
    buf = np.empty(sizes + 8 * g * n + 2 * 12 * n + 2 * 2 * g * n)
    S, o = _take(buf, 0, (rows, 4))
    TM, o = _take(buf, o, (2, M, 4, M))
    G, o = _take(buf, o, (2, 2, 4))
    Gb, o = _take(buf, o, (4, 2, 2, M))
    Fv, o = _take(buf, o, (n + 1,))
    Fw, o = _take(buf, o, (n + 1,))
    sm, o = _take(buf, o, (3 * M,))
    t, o = _take(buf, o, (4, n))
    Q, o = _take(buf, o, (rows, 7, n))
    P, o = _take(buf, o, (8, g, n))
    K, o = _take(buf, o, (2, 12, n))
    AS, o = _take(buf, o, (2, 2 * g * n))
    return S, TM, G, Gb, Fv, Fw, sm, t, Q, P, K, AS


@njit(cache=True)
def step(v, w, T, t_star, dt, ds, rate, n_tension, tabs, C, ft, N, aero, prm):  # pragma: no cover - compiled
    """One forced step in place (`ader_source_nb.step_into` with src for ader3); returns (work, loss)."""
    sc = step_scratch(v.shape[0], v.shape[1])
    sums(v, w, C, sc[7], sc[0])
    return step_into(v, w, T, t_star, dt, ds, rate, n_tension, tabs, C, ft, N, aero, prm, sc)


# -- the run driver's step (`solver.run.compiled_loop.run`; nodes: `ader_nb.run_nodes`):
# state (v, w, cv, cw, sc), sc = `step_scratch` with the sums of the current state; prm the common ADER prm
# (`ader_nb.run_step`) + (ft, N, aero, aprm) ------------------------------------------------------------------
@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """One forced step with the sources in the predictor, the sums of the new state and its T*:
    (T*, work, loss)."""
    v, w, _, _, sc = state
    C, tabs, rate, _, _, _, _, ds, S0, Lam, ft, N, aero, aprm = prm
    work, loss = step_into(v, w, T, t, dt, ds, rate, Lam, tabs, C, ft, N, aero, aprm, sc)
    sums(v, w, C, sc[7], sc[0])
    run_ends(state, prm, w0, w1)
    return tension(sc[0], ds, S0, Lam), work, loss
