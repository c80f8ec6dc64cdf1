"""Fast compiled ADER steps for any fixed stencil (order m, left shift r): the step written as the linear map
it is, for every m (`ader3_nb` is the hand-specialised m = 3, r = 1 case of the same idea).

With a fixed stencil and T^(k) given, one ADER step is linear in the cell averages (v, w): reconstruction,
Cauchy-Kovalevskaya predictor, traces at the Gauss times and Godunov flux are all linear maps. The cable's
nonlinearity enters only through T^(k), k = 0..m-1 (the tension and its time derivatives from the tension
law, `ader_core.predictor`), and those come from a few sums over the cells of the current state:

1. Predictor structure. With D_l = d^l/ds^l of w (l even) or v (l odd) and E_l = d^l/ds^l of v (l even) or
   w (l odd), the predictor's k-th time derivatives are W^(k) = sum_l alpha[k, l] D_l and
   V^(k) = sum_l beta[k, l] E_l with scalars (alpha, beta depend on T^(j) only, not on the cell):
   alpha[0, 0] = beta[0, 0] = 1, alpha[k+1, l+1] = beta[k, l],
   beta[k+1, l+1] = sum_j C(k, j) T^(j) alpha[k-j, l]   (V^(k+1) = sum_j C(k, j) T^(j) d/ds W^(k-j)).
2. Tension law. T^(k) = (1/(2 Lambda)) sum_a C(k, a) sum_{l, l'} alpha[a, l] alpha[k-a, l'] Gram[l, l'],
   Gram[l, l'] = sum over rows and cells of int D_l D_l' ds (only l + l' <= m - 1 enter: 9 entries for
   m = 5). In a cell's local coordinate x in [-1/2, 1/2], D_l = ds^-l d^l/dx^l p, so per row the sums
   S[q] = sum_cells int d^l/dx^l p d^l'/dx^l' p' dx are exact quadratic forms of the polynomial coefficients
   (falling factorials times the moments int x^k dx, `tables`), formed cell by cell (`sums`: the
   coefficients in the order `ader_nb.coefficients` sums them, then the products; the interior cells in
   one loop that vectorises, generated per m by `_source`, and 8 interleaved partial sums over the cells,
   which vectorise without fastmath). Gram entry (0, 0) gives T* = S0 + (1/(2 Lambda)) sum ds int w^2.
3. Per step: the traces of the predictor at the Gauss times, time series of alpha and beta times the
   derivatives' values at the faces (`_time_series`, `_trace_map`, per distinct cell size ds, for unit
   polynomial coefficients), and from them the interior face flux as weights on the m + 1 averages
   u_{f-1-r..f-r+m-1} (`G`), and the m + 1 faces next to the span ends (faces 0..r and n-m+r+1..n, whose
   two cells share the end stencil 0..m-1 or n-m..n-1) as weights on those m averages (`Gb`; faces 0 and n
   without the boundary-data term).
4. Per row: the n - m interior faces by those weights (one vectorised loop), the end faces, the boundary
   data v = rate (t* + tau), the update u -= dt/ds (F_{c+1} - F_c).

Same results as `ader_nb.step_into` / `ader_nb.run_step` to round-off (tests/solver/schemes/test_ader_lin.py): only the
order of sums (and exact moments instead of Gauss quadrature in the tension integrals) differ. ds is one
value per row (spans of different lengths), Lambda a float. The vectorised interior loops are generated for
m = 2, 4, 5 (`ader_lin_loops_nb.GENERATED`); any other m runs the same maps with loops over the stencil (slower).

Kept for its measured gain over the general `ader_nb` kernel (bench/kernels_bench.py --ader-all, cell-updates/s
at 2 x 100 and 100 x 100 cells, main before the redesign): ader2 6.7x / 8.8x, ader2-r0 7.4x / 11.6x, ader4
10.7x / 17.3x, ader4-r2 6.3x / 17.1x, ader5 11.2x / 17.6x."""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.model.physics_nb import end_flux_left, end_flux_right, flux
from solver.model.physics_nb import tension as tension_law
from solver.schemes.ader_lin_loops_nb import (
    _flux_int2,
    _flux_int4,
    _flux_int5,
    _sums_int2,
    _sums_int4,
    _sums_int5,
    tables,
)
from solver.schemes.ader_nb import end_data_sums, run_ends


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
def _sums_generic(v, w, C, r, prods, Bw, A, t, ni):  # pragma: no cover - compiled
    """`_sums_int{m}` for any m: coefficients and products by passes over the cells; A: work (2, m, >= n)."""
    m = C.shape[0]
    for comp in range(2):
        u = v if comp == 0 else w
        for d in range(m):
            a = A[comp, d]
            c0 = C[r, d, 0]
            for j in range(ni):
                a[j] = c0 * u[j]
            for o in range(1, m):
                co = C[r, d, o]
                for j in range(ni):
                    a[j] += co * u[j + o]
    t[:, :ni] = 0.0
    for q in range(Bw.shape[0]):
        tq = t[q]
        for p in range(prods.shape[0]):
            k = Bw[q, p]
            if k != 0.0:
                x, y = A[prods[p, 0], prods[p, 1]], A[prods[p, 2], prods[p, 3]]
                for j in range(ni):
                    tq[j] += k * x[j] * y[j]


@njit(cache=True)
def _sums_cells(v, w, C, r, prods, Bw, A, t, ni):  # pragma: no cover - compiled
    """t[q, j] for the cells whose stencils (shift r) start at j = 0..ni-1 of v, w."""
    m = C.shape[0]
    if m == 2:
        _sums_int2(v, w, C, r, t, ni)
    elif m == 4:
        _sums_int4(v, w, C, r, t, ni)
    elif m == 5:
        _sums_int5(v, w, C, r, t, ni)
    else:
        _sums_generic(v, w, C, r, prods, Bw, A, t, ni)


@njit(cache=True)
def sums(v, w, C, r, prods, Bw, A, t, te, S):  # pragma: no cover - compiled
    """S[i, q] = sum over the cells of row i of int d^l/dx^l p d^l'/dx^l' p' dx, (l, l') = gl[q] (module
    docstring, item 2). Work: A (2, m, n), t (len(gl), n), te (len(gl), 1)."""
    m = C.shape[0]
    rows, n = v.shape
    ni = n - m + 1  # interior cells c = r..n-m+r (stencil start j = c - r)
    nq = Bw.shape[0]
    for i in range(rows):
        vi, wi = v[i], w[i]
        _sums_cells(vi, wi, C, r, prods, Bw, A, t, ni)
        for q in range(nq):
            S[i, q] = _lane_sum(t[q], ni)
        for c in range(n):  # the cells with one-sided stencils: c < r and c > n - m + r
            if r <= c <= n - m + r:
                continue
            s = 0 if c < r else n - m
            _sums_cells(vi[s:], wi[s:], C, c - s, prods, Bw, A, te, 1)
            for q in range(nq):
                S[i, q] += te[q, 0]
    return S


@njit(cache=True)
def tension(S, ds, S0, n_tension):  # pragma: no cover - compiled
    """T* = S0 + (1/(2 Lambda)) sum over rows of ds int w^2 (sum q = 0)."""
    total = 0.0
    for i in range(S.shape[0]):
        total += ds[i] * S[i, 0]
    return tension_law(S0, total, n_tension)


@njit(cache=True)
def _structure(S, gl, ds, n_tension, combs, rates, Tk, al, be, Gt):  # pragma: no cover - compiled
    """alpha, beta (module docstring, item 1) and, when rates, T^(k) for k = 1..m-1 into Tk (Tk[0] = T
    given) from the sums S (item 2); Tk[1:] = 0 otherwise."""
    m = Tk.shape[0]
    Gt[:] = 0.0
    if rates:
        for i in range(S.shape[0]):
            hi = 1.0 / ds[i]
            for q in range(gl.shape[0]):
                l, lp = gl[q, 0], gl[q, 1]
                h = ds[i]  # ds^(1 - l - l'): the cell's length times the derivatives' factors
                for _ in range(l + lp):
                    h *= hi
                Gt[l, lp] += h * S[i, q]
        for l in range(m):
            for lp in range(l + 1, m):
                Gt[lp, l] = Gt[l, lp]
    al[:] = 0.0
    be[:] = 0.0
    al[0, 0] = 1.0
    be[0, 0] = 1.0
    for k in range(1, m):
        for l in range(k):
            al[k, l + 1] = be[k - 1, l]
            acc = 0.0
            for j in range(k):
                acc += combs[k - 1, j] * Tk[j] * al[k - 1 - j, l]
            be[k, l + 1] = acc
        total = 0.0
        if rates:
            for a in range(k + 1):
                part = 0.0
                for l in range(a + 1):
                    for lp in range(k - a + 1):
                        part += al[a, l] * al[k - a, lp] * Gt[l, lp]
                total += combs[k, a] * part
        Tk[k] = total / (2.0 * n_tension)


@njit(cache=True)
def _time_series(al, be, tabs, ff, X):  # pragma: no cover - compiled
    """X[0 (W) or 1 (V), side (0 right, 1 left), d, l, g] = sum_k (alpha or beta)[k, l] tau_g^k / k! times
    d^l/dx^l x^d at the face: the predictor's traces per unit coefficient before the factor ds^-l."""
    tpow, pR, pL = tabs[6], tabs[8], tabs[9]
    m, ng = tpow.shape
    for l in range(m):
        for g in range(ng):
            xa = xb = 0.0
            for k in range(l, m):
                xa += al[k, l] * tpow[k, g]
                xb += be[k, l] * tpow[k, g]
            for d in range(l, m):
                for side in range(2):
                    p = pR[d - l] if side == 0 else pL[d - l]
                    X[0, side, d, l, g] = xa * ff[d, l] * p
                    X[1, side, d, l, g] = xb * ff[d, l] * p


@njit(cache=True)
def _trace_map(X, ds, TM):  # pragma: no cover - compiled
    """TM[comp, d, t, g]: trace t (0 v right, 1 w right, 2 v left, 3 w left) at Gauss time g of the
    predictor of one cell whose only nonzero coefficient is a_d = 1 of component comp (0 v, 1 w):
    W^(k) = sum_l alpha[k, l] D_l takes the l of w's parity (even for w), V^(k) the opposite."""
    m, ng = X.shape[3], X.shape[4]
    hi = 1.0 / ds
    hi2 = hi * hi
    for comp in range(2):
        for d in range(m):
            for t in range(4):
                side = t // 2
                kind = 0 if t % 2 == 1 else 1  # W traces (t = 1, 3) from alpha, V traces from beta
                l0 = 0 if (comp == 1) == (kind == 0) else 1  # D_l: w for even l; E_l: v for even l
                for g in range(ng):
                    acc = 0.0
                    h = 1.0 if l0 == 0 else hi  # ds^-l
                    for l in range(l0, d + 1, 2):
                        acc += X[kind, side, d, l, g] * h
                        h *= hi2
                    TM[comp, d, t, g] = acc


@njit(cache=True)
def _face_weights(TM, C, r, Tg, cg, wt, G, Gb):  # pragma: no cover - compiled
    """The time-averaged face fluxes as weights on cell averages, from the trace map TM.

    G[out, comp, o]: interior face f (cells f - 1 and f both with shift r), flux out (0 F_v, 1 F_w) per
    unit average of component comp in cell f - 1 - r + o, o = 0..m.
    Gb[e, out, comp, o], e = 0..m: the faces f = e (e <= r) and f = n - m + e (e > r), whose left cell has
    shift e - 1 and right cell shift e in the end stencil (averages o = 0..m-1 from s = 0, n - m + o at
    s = 1); faces 0 and n: F_v without the boundary-data term, F_w weights zero."""
    m = C.shape[0]
    ng = Tg.shape[0]
    G[:] = 0.0
    Gb[:] = 0.0
    for comp in range(2):
        for d in range(m):
            # per unit coefficient d of comp: the face's left cell (its right traces 0, 1), right cell
            # (left traces 2, 3), the cell at s = 0 (left traces), the cell at s = 1 (right traces)
            fvL = fwL = fvR = fwR = f0 = f1 = 0.0
            for g in range(ng):  # the flux is linear: a unit state on one side, zero on the other
                vl, wl = TM[comp, d, 0, g], TM[comp, d, 1, g]
                vr, wr = TM[comp, d, 2, g], TM[comp, d, 3, g]
                a, b = flux(vl, wl, 0.0, 0.0, Tg[g], cg[g])
                fvL += a * wt[g]
                fwL += b * wt[g]
                a, b = flux(0.0, 0.0, vr, wr, Tg[g], cg[g])
                fvR += a * wt[g]
                fwR += b * wt[g]
                f0 += end_flux_left(vr, wr, 0.0, Tg[g], cg[g]) * wt[g]
                f1 += end_flux_right(vl, wl, 0.0, Tg[g], cg[g]) * wt[g]
            for o in range(m):
                cr = C[r, d, o]
                G[0, comp, o] += fvL * cr
                G[1, comp, o] += fwL * cr
                G[0, comp, o + 1] += fvR * cr
                G[1, comp, o + 1] += fwR * cr
                Gb[0, 0, comp, o] += f0 * C[0, d, o]
                Gb[m, 0, comp, o] += f1 * C[m - 1, d, o]
                for e in range(1, m):
                    Gb[e, 0, comp, o] += fvL * C[e - 1, d, o] + fvR * C[e, d, o]
                    Gb[e, 1, comp, o] += fwL * C[e - 1, d, o] + fwR * C[e, d, o]


@njit(cache=True)
def _flux_generic(v, w, G, Fv, Fw, nf, f0):  # pragma: no cover - compiled
    """`_flux_int{m}` for any m: one pass over the faces per stencil cell."""
    p, q, s, t = G[0, 0, 0], G[0, 1, 0], G[1, 0, 0], G[1, 1, 0]
    for j in range(nf):
        a, b = v[j], w[j]
        Fv[f0 + j] = p * a + q * b
        Fw[f0 + j] = s * a + t * b
    for o in range(1, G.shape[2]):
        p, q, s, t = G[0, 0, o], G[0, 1, o], G[1, 0, o], G[1, 1, o]
        for j in range(nf):
            a, b = v[j + o], w[j + o]
            Fv[f0 + j] += p * a + q * b
            Fw[f0 + j] += s * a + t * b


@njit(cache=True)
def scratch(rows, n, m, P, nq):  # pragma: no cover - compiled
    """Work arrays: sums S; (A, t, te) of `sums`; Tk, (alpha, beta, Gram) of `_structure`; X of
    `_time_series`; TM of `_trace_map`; fluxes Fv, Fw; Tg, cg (T and c at the Gauss times)."""
    return (np.zeros((rows, nq)), np.empty((2, m, n)), np.empty((nq, n)), np.empty((nq, 1)), np.zeros(m),
            np.empty((m, m)), np.empty((m, m)), np.empty((m, m)), np.zeros((2, 2, m, m, m)), np.empty((2, m, 4, m)),
            np.empty(n + 1), np.empty(n + 1), np.empty(m), np.empty(m))  # fmt: skip


@njit(cache=True)
def distinct(ds):  # pragma: no cover - compiled
    """(the distinct cell sizes, the index of every row's among them)."""
    same = True
    for i in range(ds.shape[0]):
        same = same and ds[i] == ds[0]
    if same:
        return ds[:1].copy(), np.zeros(ds.shape[0], dtype=np.int64)
    u = np.unique(ds)
    return u, np.searchsorted(u, ds)


@njit(cache=True)
def step_into(v, w, T, t_star, dt, ds, du, di, rate, law, n_tension, tabs, lt, r, G, Gb, sc):  # noqa: E501  # pragma: no cover
    """One step in place; sc[0] (S) holds the sums of the current state (`sums`) when law and T > 0.
    du, di: `distinct(ds)`; G, Gb: work (len(du), ...) for the weights of every distinct ds."""
    C, gl, combs, ff = lt[0], lt[2], lt[6], lt[7]
    S, Tk, al, be, Gt, X, TM, Fv, Fw, Tg, cg = sc[0], sc[4], sc[5], sc[6], sc[7], sc[8], sc[9], sc[10], sc[11], \
        sc[12], sc[13]  # fmt: skip
    taus, tpk, fact, wt = tabs[3], tabs[4], tabs[5], tabs[7]
    rows, n = v.shape
    m = C.shape[0]
    Tk[:] = 0.0
    Tk[0] = max(T, 0.0)
    _structure(S, gl, ds, n_tension, combs, law and T > 0.0, Tk, al, be, Gt)
    kc, kct, kw, kwt = end_data_sums(Tk, tpk, fact, taus, wt, Tg, cg)  # the boundary data's sums
    _time_series(al, be, tabs, ff, X)
    for u in range(du.shape[0]):  # the linear maps depend on the cell size
        _trace_map(X, du[u], TM)
        _face_weights(TM, C, r, Tg, cg, wt, G[u], Gb[u])
    for i in range(rows):
        Gi, Gbi = G[di[i]], Gb[di[i]]
        vi, wi = v[i], w[i]
        # interior faces f = r + 1 + j, j = 0..n-m-1, on the averages j..j+m
        if m == 2:
            _flux_int2(vi, wi, Gi, Fv, Fw, n - m, r + 1)
        elif m == 4:
            _flux_int4(vi, wi, Gi, Fv, Fw, n - m, r + 1)
        elif m == 5:
            _flux_int5(vi, wi, Gi, Fv, Fw, n - m, r + 1)
        else:
            _flux_generic(vi, wi, Gi, Fv, Fw, n - m, r + 1)
        for e in range(m + 1):  # the faces next to the span ends
            f, base = (e, 0) if e <= r else (n - m + e, n - m)
            av = aw = 0.0
            for o in range(m):
                a, b = vi[base + o], wi[base + o]
                av += Gbi[e, 0, 0, o] * a + Gbi[e, 0, 1, o] * b
                aw += Gbi[e, 1, 0, o] * a + Gbi[e, 1, 1, o] * b
            Fv[f], Fw[f] = av, aw
        # span ends: v = b(tau) = rate (t* + tau); F_v gets +- int c b, F_w = -int b
        cb = rate[i] * (t_star * kc + kct)
        fwb = rate[i] * (t_star * kw + kwt)
        Fv[0] += cb
        Fv[n] -= cb
        Fw[0] = -fwb
        Fw[n] = -fwb
        lam = dt / ds[i]
        for c in range(n):
            vi[c] -= lam * (Fv[c + 1] - Fv[c])
            wi[c] -= lam * (Fw[c + 1] - Fw[c])


@njit(cache=True)
def _step(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, lt, r):  # pragma: no cover - compiled
    C, prods, Bw = lt[0], lt[1], lt[3]
    m = C.shape[0]
    rows, n = v.shape
    sc = scratch(rows, n, m, prods.shape[0], Bw.shape[0])
    du, di = distinct(ds)
    G, Gb = np.empty((du.shape[0], 2, 2, m + 1)), np.empty((du.shape[0], m + 1, 2, 2, m))
    if law and T > 0.0:
        sums(v, w, C, r, prods, Bw, sc[1], sc[2], sc[3], sc[0])
    step_into(v, w, T, t_star, dt, ds, du, di, rate, law, n_tension, tabs, lt, r, G, Gb, sc)


def step(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, m, r) -> None:
    """One step in place (`ader_nb.step` for the order-m stencil with left shift r); tabs: `Ader._tabs`."""
    _step(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, tables(m, r), r)


# -- the run driver's step (`solver.run.compiled_loop.run`; nodes: `ader_nb.run_nodes`):
# state (v, w, cv, cw, sc, G, Gb), sc[0] the sums of the current state on entry and after every step; prm the
# common ADER prm (`ader_nb.run_step`) + (lt, r, du, di) -------------------------------------------------------
def run_state(v, w, ds, m, r) -> tuple:
    """The state tuple and (du, di) for `run_step`, the sums of the current state filled in."""
    lt = tables(m, r)
    C, prods, Bw = lt[0], lt[1], lt[3]
    rows, n = v.shape
    sc = scratch(rows, n, m, prods.shape[0], Bw.shape[0])
    du, di = distinct(ds)
    G, Gb = np.empty((du.shape[0], 2, 2, m + 1)), np.empty((du.shape[0], m + 1, 2, 2, m))
    sums(v, w, C, r, prods, Bw, sc[1], sc[2], sc[3], sc[0])
    shape = v.shape + (m,)
    return (v, w, np.empty(shape), np.empty(shape), sc, G, Gb), (du, di)


@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """One step, the sums of the new state and its T*: (T*, 0, 0)."""
    v, w, _, _, sc, G, Gb = state
    _, tabs, rate, _, _, _, _, ds, S0, Lam, lt, r, du, di = prm
    C, prods, Bw = lt[0], lt[1], lt[3]
    step_into(v, w, T, t, dt, ds, du, di, rate, True, Lam, tabs, lt, r, G, Gb, sc)
    sums(v, w, C, r, prods, Bw, sc[1], sc[2], sc[3], sc[0])
    run_ends(state, prm, w0, w1)
    return tension(sc[0], ds, S0, Lam), 0.0, 0.0
