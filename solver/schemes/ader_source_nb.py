"""Compiled (numba) forced ADER step (wind and damping; `solver.model.forcing`) for any stencil, and its
`run_step` for the run driver (`solver.run.compiled_loop.run`).

- Sources in the space-time predictor (`ader_source.SourcePredictor` inside `ader_core.step`): m Picard
  passes of the Cauchy-Kovalevskaya predictor with the source's time derivatives fitted at the m x m
  space-time Gauss points, then the finite-volume update with the space-time Gauss average of the source.
- Strang splitting (`Forcing.kick`: half a source step by RK4 at the scheme's source points, the transport
  step, half a source step; `_ader_kick`).

The step returns the tension law's T* = S0 + (1/(2 Lambda)) sum int w^2 of the new state and the work and
damping loss of the step. Cell sizes come per row (`ds`, shape (rows,)) and Lambda (`n_tension`) as a float.
The arithmetic follows the numpy code operation by operation (no fastmath); only the order of some sums
differs, so results agree with the per-step loop to round-off (tests/solver/run/test_forced_compiled.py).
The force: `solver.model.physics_nb.forces`; the RK4 source step: `solver.model.forcing_nb.kick_rho`. A mass ratio
per row (tabs[10] = 1 / rho, docs/ice_shedding.md) divides T^(j) in the predictor and the sources.
Arrays: ADER averages (rows, n), coefficients (rows, n, m), predictor terms (m, rows, n, m) with the
time-derivative order first, source values (rows, n, q, j) at space point q and time point j.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from solver.model.forcing_nb import kick_rho
from solver.model.physics_nb import forces, source, tension
from solver.schemes.ader_nb import _at_gauss, coefficients, flux_update, run_ends, tension_derivative, w2_per_span


# -- the ADER step, with or without the sources in the predictor --------------------------------------
@njit(cache=True)
def _predictor(cv, cw, T, ds, law, n_tension, combs, PQ, wq, V, W, Wq, Sk, use_src, Tk, ir):  # pragma: no cover
    """ader_core.predictor: V[k], W[k] (k = 0..m-1) and T^(k) into Tk; with use_src the source's
    time derivatives Sk[k] (coefficients in x, all m slots) join d^{k+1}v/dt^{k+1}. ir: 1 / rho per row
    (row i's v equation takes T^(j) / rho_i, docs/ice_shedding.md)."""
    rows, n, m = cv.shape
    for k in range(m):
        Tk[k] = 0.0
    V[0] = cv
    W[0] = cw
    Tk[0] = max(T, 0.0)
    if law and T > 0.0:
        _at_gauss(W[0], PQ, Wq[0])
    for k in range(m):
        if k >= 1 and law and T > 0.0:  # T^(k) from the tension law (Leibniz rule), needs W[0..k]
            _at_gauss(W[k], PQ, Wq[k])
            Tk[k] = tension_derivative(k, Wq, combs, wq, ds, n_tension)
        if k == m - 1:
            break
        for i in range(rows):  # V[k+1] = sum_j C(k, j) T^(j) d/ds W[k-j] (+ S^(k));  W[k+1] = d/ds V[k]
            for c in range(n):
                for d in range(m - 1):
                    dd = (d + 1) / ds[i]
                    acc = 0.0
                    for j in range(k + 1):
                        if Tk[j] != 0.0:
                            acc += combs[k, j] * Tk[j] * ir[i] * (W[k - j, i, c, d + 1] * dd)
                    if use_src:
                        acc = acc + Sk[k, i, c, d]
                    V[k + 1, i, c, d] = acc
                    W[k + 1, i, c, d] = V[k, i, c, d + 1] * dd
                V[k + 1, i, c, m - 1] = Sk[k, i, c, m - 1] if use_src else 0.0
                W[k + 1, i, c, m - 1] = 0.0
    return Tk


@njit(cache=True)
def _source(V, PQ, tpow, t_star, taus, rate, N, aero, prm, S, buf, rule, ds, with_work, ir):  # pragma: no cover
    """The source S (rows, n, q, j) at the space-time Gauss points of the predicted v (`Forcing.point_source`),
    the forces per length over rho (ir = 1 / rho per row); with_work: also (work, loss), the sums over spans of
    ds times the Gauss sums (rule[q, j]) of the dynamic force's power and of the damping loss
    (`SourcePredictor`; the forces', no rho), else (0, 0). buf: (6, N n q j)."""
    m, rows, n, _ = V.shape
    mq, mt = PQ.shape[0], taus.shape[0]
    c_star = prm[5]
    Y, Z, FY, FZ = buf[0], buf[1], buf[2], buf[3]
    p = 0
    for i in range(N):  # the velocities Y*_t (z) and Z*_t (y) at the points, then the forces, then S
        for c in range(n):
            for q in range(mq):
                for j in range(mt):
                    vz = 0.0
                    vy = 0.0
                    for k in range(m):  # v's k-th time derivative at x_q, then its Taylor series at tau_j
                        az = 0.0
                        ay = 0.0
                        for d in range(m):
                            az += V[k, i, c, d] * PQ[q, d]
                            ay += V[k, N + i, c, d] * PQ[q, d]
                        vz += az * tpow[k, j]
                        vy += ay * tpow[k, j]
                    tt = t_star + taus[j]
                    Z[p] = vz - rate[i] * tt
                    Y[p] = vy - rate[N + i] * tt
                    p += 1
    forces(Y, Z, FY, FZ, buf[4], buf[5], aero, prm)
    work = 0.0
    loss = 0.0
    p = 0
    for i in range(N):
        pw = 0.0
        ls = 0.0
        for c in range(n):
            for q in range(mq):
                for j in range(mt):
                    y, z, fy, fz = Y[p], Z[p], FY[p], FZ[p]
                    p += 1
                    sy, sz, pw_, ls_ = source(y, z, fy, fz, c_star)
                    S[i, c, q, j] = sz * ir[i]
                    S[N + i, c, q, j] = sy * ir[N + i]
                    if with_work:
                        pw += pw_ * rule[q, j]
                        ls += ls_ * rule[q, j]
        work += ds[i] * pw
        loss += ds[i] * ls
    return work, loss


@njit(cache=True)
def _fit(S, fit_x, fit_t, dtp, Sk):  # pragma: no cover - compiled
    """Sk[k] = the k-th time derivative of the interpolant of S in x and tau, as coefficients in x:
    C[d, k] = sum_qj fit_x[d, q] S[q, j] fit_t[k, j], Sk[k, ..., d] = C[d, k] / dt^k (`SourcePredictor`)."""
    rows, n, mq, mt = S.shape
    m = fit_x.shape[0]
    A = np.empty((mq, m))
    for i in range(rows):
        for c in range(n):
            for q in range(mq):
                for k in range(m):
                    a = 0.0
                    for j in range(mt):
                        a += S[i, c, q, j] * fit_t[k, j]
                    A[q, k] = a
            for d in range(m):
                for k in range(m):
                    acc = 0.0
                    for q in range(mq):
                        acc += fit_x[d, q] * A[q, k]
                    Sk[k, i, c, d] = acc / dtp[k]


@njit(cache=True)
def scratch(rows, n, m):  # pragma: no cover - compiled
    """Work arrays of `step_into`: V, W, Wq, Sk (m, rows, n, m), S (rows, n, m, m), traces (4, n, m)."""
    return (np.zeros((m, rows, n, m)), np.zeros((m, rows, n, m)), np.empty((m, rows, n, m)),
            np.zeros((m, rows, n, m)), np.empty((rows, n, m, m)), np.empty((4, n, m)))  # fmt: skip


@njit(cache=True)
def step_into(v, w, cv, cw, T, t_star, dt, ds, rate, law, n_tension, tabs, stabs, src, N, aero, prm, sc):  # noqa: E501  # pragma: no cover  # fmt: skip
    """One ADER step in place (`ader_core.step`); src: with the sources in the predictor
    (`ader_source.SourcePredictor`, m Picard passes). Returns (work, loss) of the step (0 without src)."""
    combs, PQ, wq, taus, tpk, fact, tpow, wt, pR, pL = tabs[:10]
    ir = tabs[10]
    fit_x, fit_t, dtp, rule = stabs
    V, W, Wq, Sk, S, tr = sc
    rows, n, m = cv.shape
    Tk = np.zeros(m)
    work = 0.0
    loss = 0.0
    if src:
        buf = np.empty((6, N * n * m * m))
        for p in range(m):
            _predictor(cv, cw, T, ds, law, n_tension, combs, PQ, wq, V, W, Wq, Sk, p > 0, Tk, ir)
            work, loss = _source(V, PQ, tpow, t_star, taus, rate, N, aero, prm, S, buf, rule, ds, p == m - 1, ir)
            if p < m - 1:
                _fit(S, fit_x, fit_t, dtp, Sk)
        work *= dt
        loss *= dt
    else:
        _predictor(cv, cw, T, ds, law, n_tension, combs, PQ, wq, V, W, Wq, Sk, False, Tk, ir)
    flux_update(v, w, V, W, Tk, t_star, dt, ds, rate, tabs, tr, src, S, rule)
    return work, loss


# -- the run loops -------------------------------------------------------------------------------------
PREDICTOR, STRANG = 0, 1


@njit(cache=True)
def _ader_kick(v, cv, PQ, wq, ds, b, N, tau, aero, prm, vp, wp, dv, ks, ir):  # pragma: no cover - compiled
    """`Forcing.kick` on an ADER state: v at the m Gauss points of every cell (`Ader.source_points`),
    RK4 (the accelerations over rho, ir = 1 / rho per row), the increments' Gauss averages added to the cell
    averages (`Ader.add_at_points`)."""
    rows, n, m = cv.shape
    for i in range(rows):
        for c in range(n):
            for g in range(m):
                acc = 0.0
                for d in range(m):
                    acc += cv[i, c, d] * PQ[g, d]
                vp[i, c * m + g] = acc
    for i in range(N):
        for c in range(n):
            for g in range(m):
                wp[i, c * m + g] = ds[i] * wq[g]
    work, loss = kick_rho(vp, wp, b, N, tau, aero, prm, dv, ks, ir)
    for i in range(rows):
        for c in range(n):
            acc = 0.0
            for g in range(m):
                acc += dv[i, c * m + g] * wq[g]
            v[i, c] += acc
    return work, loss


# -- the run driver's step (`solver.run.compiled_loop.run`; nodes: `ader_nb.run_nodes`):
# state (v, w, cv, cw, V, W, Wq, tr, buf, sc, vp, wp, dv, ks, b), prm the common ADER prm (`ader_nb.run_step`)
# + (stabs, N, aero, aprm, method) -----------------------------------------------------------------------------
@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """A forced ADER step with the tension law: method PREDICTOR (the sources in the predictor,
    `Ader.step_forced`) or STRANG (`Forcing.kick`, step, `Forcing.kick`). cv, cw hold the state's
    coefficients on entry and on return. Returns (T*, work, loss) of the step."""
    v, w, cv, cw, _, _, _, _, buf, sc, vp, wp, dv, ks, b = state
    C, tabs, rate, starts, eno, _, _, ds, S0, Lam, stabs, N, aero, aprm, method = prm
    PQ, wq = tabs[1], tabs[2]
    rows = v.shape[0]
    if method == PREDICTOR:
        work, loss = step_into(v, w, cv, cw, T, t, dt, ds, rate, True, Lam, tabs, stabs, True, N, aero, aprm, sc)
    else:
        work = 0.0
        loss = 0.0
        for half in range(2):
            if half == 1:
                step_into(v, w, cv, cw, T, t, dt, ds, rate, True, Lam, tabs, stabs, False, N, aero, aprm, sc)
                coefficients(v, starts, eno, C, cv)
            for r in range(rows):
                b[r] = rate[r] * (t + half * dt)
            wk, ls = _ader_kick(v, cv, PQ, wq, ds, b, N, 0.5 * dt, aero, aprm, vp, wp, dv, ks, tabs[10])
            work += wk
            loss += ls
            coefficients(v, starts, eno, C, cv)
    coefficients(v, starts, eno, C, cv)
    coefficients(w, starts, eno, C, cw)
    run_ends(state, prm, w0, w1)
    return tension(S0, w2_per_span(cw, PQ, wq, ds, buf).sum(), Lam), work, loss


def run_state(v, w, cv, cw, N: int, m: int) -> tuple:
    """The state tuple of `run_step` around the averages v, w and their coefficients cv, cw."""
    from solver.schemes.ader_nb import scratch as ader_scratch

    rows, n = v.shape
    P = n * m
    return (v, w, cv, cw, *ader_scratch(rows, n, m), np.empty(rows), scratch(rows, n, m), np.empty((rows, P)),
            np.empty((N, P)), np.empty((rows, P)), np.empty((12, N, P)), np.empty(rows))  # fmt: skip


@lru_cache(maxsize=16)
def source_tables(m: int, dt: float) -> tuple:
    """The tables of the source predictor for order m and time step dt (`ader_source`): the fits'
    inverse matrices fit_x[d, q], fit_t[k, j], dt^k, and the space-time Gauss rule rule[q, j]."""
    from solver.schemes import ader_core, ader_source

    fit_x, fit_t = ader_source._fits(m)
    wq = ader_core.gauss(m)[1]
    dtp = np.array([dt**k for k in range(m)])
    return np.ascontiguousarray(fit_x), np.ascontiguousarray(fit_t), dtp, wq[:, None] * wq[None, :]
