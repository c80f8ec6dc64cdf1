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

Same results as `ader_nb.step_into` / `ader_nb.advance` to round-off (`tests/test_ader_lin.py`): only the
order of sums (and exact moments instead of Gauss quadrature in the tension integrals) differ. ds is one
value per row (spans of different lengths), Lambda a float. The vectorised interior loops are generated for
m = 2, 4, 5 (`GENERATED`); any other m runs the same maps with loops over the stencil (slower).
"""

from __future__ import annotations

import math
from functools import cache
from math import comb, factorial

import numpy as np
from numba import njit

from solver.schemes.ader3_nb import _lane_sum
from solver.schemes.ader_nb import coefficients
from solver.schemes.reconstruct import stencil_matrices
from solver.schemes.upwind_nb import NONFINITE, OK, UNSTABLE

#: Orders with generated interior loops (`_source`); ader3 (m = 3, r = 1) runs `ader3_nb`.
GENERATED = (2, 4, 5)


@cache
def tables(m: int, r: int) -> tuple:
    """(C, prods, gl, Bw, eR, eL, combs, ff) of the order-m stencil with left shift r:

    gl[q] = (l, l'), l <= l', l + l' <= m - 1: the Gram entries; prods[p] = (comp a, degree d, comp b,
    degree d') (comp 0 v, 1 w): the products of polynomial coefficients a_d b_d' they need; Bw[q, p]: sum q
    in the local coordinate as a combination of the products p; eR, eL: w at s = 1 (cell n - 1) and s = 0
    (cell 0) as weights on the end stencil's averages; combs[a, b] = C(a, b); ff[d, l] = d! / (d - l)!."""
    C = stencil_matrices(m)
    gl, terms = [], []
    for l in range(m):
        for lp in range(l, m - l):
            gl.append((l, lp))
            cl, clp = (1 if l % 2 == 0 else 0), (1 if lp % 2 == 0 else 0)
            for d in range(l, m):
                for dp in range(lp, m):
                    k = d - l + dp - lp
                    if k % 2:
                        continue  # int x^k over [-1/2, 1/2] vanishes
                    f = factorial(d) / factorial(d - l) * factorial(dp) / factorial(dp - lp)
                    a, b = (cl, d), (clp, dp)
                    terms.append((len(gl) - 1, min(a, b) + max(a, b), f * 0.5**k / (k + 1)))
    keys = sorted({t[1] for t in terms})
    Bw = np.zeros((len(gl), len(keys)))
    for q, key, f in terms:
        Bw[q, keys.index(key)] += f
    pR, pL = 0.5 ** np.arange(m), (-0.5) ** np.arange(m)
    eR, eL = C[m - 1].T @ pR, C[0].T @ pL
    combs = np.array([[float(comb(a, b)) for b in range(m)] for a in range(m)])
    ff = np.array([[factorial(d) / factorial(d - l) if l <= d else 0.0 for l in range(m)] for d in range(m)])
    return C, np.array(keys, dtype=np.int64), np.array(gl, dtype=np.int64), Bw, eR, eL, combs, ff


def _source(m: int) -> str:
    """Source of `_sums_int{m}` and `_flux_int{m}`: the interior loops with the stencil unrolled, so that
    they vectorise (the block between the markers below is this text for m in GENERATED)."""
    _, prods, gl, Bw, *_ = tables(m, 0)
    name = {0: "b", 1: "a"}  # v coefficients b_d, w coefficients a_d
    K = m + 1
    L = ["@njit(cache=True)", f"def _sums_int{m}(v, w, C, r, t, ni):  # pragma: no cover - compiled",
         f'    """The sums of `sums` for the interior cells, one per column j of t (m = {m})."""']  # fmt: skip
    for d in range(m):
        L.append(
            "    " + ", ".join(f"c{d}{o}" for o in range(m)) + " = " + ", ".join(f"C[r, {d}, {o}]" for o in range(m))
        )
    L.append("    for j in range(ni):")
    for u in "vw":
        L.append("        " + ", ".join(f"{u}{o}" for o in range(m)) + " = "
                 + ", ".join(f"{u}[j + {o}]" if o else f"{u}[j]" for o in range(m)))  # fmt: skip
    used = {
        f"{name[x[0]]}{x[1]}" for p in range(prods.shape[0]) if Bw[:, p].any() for x in (prods[p, :2], prods[p, 2:])
    }
    for u, c in (("w", "a"), ("v", "b")):
        for d in range(m):
            if f"{c}{d}" in used:
                L.append(f"        {c}{d} = " + " + ".join(f"c{d}{o} * {u}{o}" for o in range(m)))
    for q in range(len(gl)):
        groups: dict[str, list[str]] = {}
        for p in range(prods.shape[0]):
            k = Bw[q, p]
            if k != 0.0:
                ca, da, cb, db = prods[p]
                y = f"{name[cb]}{db}"
                groups.setdefault(f"{name[ca]}{da}", []).append(y if k == 1.0 else f"{float(k)!r} * {y}")
        parts = [f"{x} * {ys[0]}" if len(ys) == 1 else f"{x} * ({' + '.join(ys)})" for x, ys in groups.items()]
        L.append(f"        t[{q}, j] = " + " + ".join(parts))
    L += ["", "", "@njit(cache=True)", f"def _flux_int{m}(v, w, G, Fv, Fw, nf, f0):  # pragma: no cover - compiled",
          f'    """The interior faces f0 + j of `step_into`, j = 0..nf-1 (m = {m})."""']  # fmt: skip
    for nm, (a, b) in zip("pqst", ((0, 0), (0, 1), (1, 0), (1, 1)), strict=True):
        L.append(
            "    " + ", ".join(f"{nm}{o}" for o in range(K)) + " = " + ", ".join(f"G[{a}, {b}, {o}]" for o in range(K))
        )
    L.append("    for j in range(nf):")
    for u in "vw":
        L.append("        " + ", ".join(f"{u}{o}" for o in range(K)) + " = "
                 + ", ".join(f"{u}[j + {o}]" if o else f"{u}[j]" for o in range(K)))  # fmt: skip
    for F, (x, y) in (("Fv", "pq"), ("Fw", "st")):
        L.append(f"        {F}[f0 + j] = (" + " + ".join(f"{x}{o} * v{o}" for o in range(K)) + ") + ("
                 + " + ".join(f"{y}{o} * w{o}" for o in range(K)) + ")")  # fmt: skip
    return "\n".join(line + ("  # noqa: E501" if len(line) > 120 else "") for line in L) + "\n"


def generated_block() -> str:
    return "\n\n".join(_source(m) for m in GENERATED)


# fmt: off
# ---- generated block: `python -m solver.schemes.ader_lin_nb` prints it (`generated_block`) ----
@njit(cache=True)
def _sums_int2(v, w, C, r, t, ni):  # pragma: no cover - compiled
    """The sums of `sums` for the interior cells, one per column j of t (m = 2)."""
    c00, c01 = C[r, 0, 0], C[r, 0, 1]
    c10, c11 = C[r, 1, 0], C[r, 1, 1]
    for j in range(ni):
        v0, v1 = v[j], v[j + 1]
        w0, w1 = w[j], w[j + 1]
        a0 = c00 * w0 + c01 * w1
        a1 = c10 * w0 + c11 * w1
        b1 = c10 * v0 + c11 * v1
        t[0, j] = a0 * a0 + a1 * 0.08333333333333333 * a1
        t[1, j] = b1 * a0


@njit(cache=True)
def _flux_int2(v, w, G, Fv, Fw, nf, f0):  # pragma: no cover - compiled
    """The interior faces f0 + j of `step_into`, j = 0..nf-1 (m = 2)."""
    p0, p1, p2 = G[0, 0, 0], G[0, 0, 1], G[0, 0, 2]
    q0, q1, q2 = G[0, 1, 0], G[0, 1, 1], G[0, 1, 2]
    s0, s1, s2 = G[1, 0, 0], G[1, 0, 1], G[1, 0, 2]
    t0, t1, t2 = G[1, 1, 0], G[1, 1, 1], G[1, 1, 2]
    for j in range(nf):
        v0, v1, v2 = v[j], v[j + 1], v[j + 2]
        w0, w1, w2 = w[j], w[j + 1], w[j + 2]
        Fv[f0 + j] = (p0 * v0 + p1 * v1 + p2 * v2) + (q0 * w0 + q1 * w1 + q2 * w2)
        Fw[f0 + j] = (s0 * v0 + s1 * v1 + s2 * v2) + (t0 * w0 + t1 * w1 + t2 * w2)


@njit(cache=True)
def _sums_int4(v, w, C, r, t, ni):  # pragma: no cover - compiled
    """The sums of `sums` for the interior cells, one per column j of t (m = 4)."""
    c00, c01, c02, c03 = C[r, 0, 0], C[r, 0, 1], C[r, 0, 2], C[r, 0, 3]
    c10, c11, c12, c13 = C[r, 1, 0], C[r, 1, 1], C[r, 1, 2], C[r, 1, 3]
    c20, c21, c22, c23 = C[r, 2, 0], C[r, 2, 1], C[r, 2, 2], C[r, 2, 3]
    c30, c31, c32, c33 = C[r, 3, 0], C[r, 3, 1], C[r, 3, 2], C[r, 3, 3]
    for j in range(ni):
        v0, v1, v2, v3 = v[j], v[j + 1], v[j + 2], v[j + 3]
        w0, w1, w2, w3 = w[j], w[j + 1], w[j + 2], w[j + 3]
        a0 = c00 * w0 + c01 * w1 + c02 * w2 + c03 * w3
        a1 = c10 * w0 + c11 * w1 + c12 * w2 + c13 * w3
        a2 = c20 * w0 + c21 * w1 + c22 * w2 + c23 * w3
        a3 = c30 * w0 + c31 * w1 + c32 * w2 + c33 * w3
        b1 = c10 * v0 + c11 * v1 + c12 * v2 + c13 * v3
        b2 = c20 * v0 + c21 * v1 + c22 * v2 + c23 * v3
        b3 = c30 * v0 + c31 * v1 + c32 * v2 + c33 * v3
        t[0, j] = a0 * (a0 + 0.16666666666666666 * a2) + a1 * (0.08333333333333333 * a1 + 0.025 * a3) + a2 * 0.0125 * a2 + a3 * 0.002232142857142857 * a3  # noqa: E501
        t[1, j] = b1 * (a0 + 0.08333333333333333 * a2) + b2 * (0.16666666666666666 * a1 + 0.025 * a3) + b3 * (0.25 * a0 + 0.0375 * a2)  # noqa: E501
        t[2, j] = a0 * 2.0 * a2 + a1 * 0.5 * a3 + a2 * 0.16666666666666666 * a2 + a3 * 0.075 * a3
        t[3, j] = b3 * (6.0 * a0 + 0.5 * a2)
        t[4, j] = b1 * (b1 + 0.5 * b3) + b2 * 0.3333333333333333 * b2 + b3 * 0.1125 * b3
        t[5, j] = b1 * 2.0 * a2 + b2 * a3 + b3 * 0.5 * a2


@njit(cache=True)
def _flux_int4(v, w, G, Fv, Fw, nf, f0):  # pragma: no cover - compiled
    """The interior faces f0 + j of `step_into`, j = 0..nf-1 (m = 4)."""
    p0, p1, p2, p3, p4 = G[0, 0, 0], G[0, 0, 1], G[0, 0, 2], G[0, 0, 3], G[0, 0, 4]
    q0, q1, q2, q3, q4 = G[0, 1, 0], G[0, 1, 1], G[0, 1, 2], G[0, 1, 3], G[0, 1, 4]
    s0, s1, s2, s3, s4 = G[1, 0, 0], G[1, 0, 1], G[1, 0, 2], G[1, 0, 3], G[1, 0, 4]
    t0, t1, t2, t3, t4 = G[1, 1, 0], G[1, 1, 1], G[1, 1, 2], G[1, 1, 3], G[1, 1, 4]
    for j in range(nf):
        v0, v1, v2, v3, v4 = v[j], v[j + 1], v[j + 2], v[j + 3], v[j + 4]
        w0, w1, w2, w3, w4 = w[j], w[j + 1], w[j + 2], w[j + 3], w[j + 4]
        Fv[f0 + j] = (p0 * v0 + p1 * v1 + p2 * v2 + p3 * v3 + p4 * v4) + (q0 * w0 + q1 * w1 + q2 * w2 + q3 * w3 + q4 * w4)  # noqa: E501
        Fw[f0 + j] = (s0 * v0 + s1 * v1 + s2 * v2 + s3 * v3 + s4 * v4) + (t0 * w0 + t1 * w1 + t2 * w2 + t3 * w3 + t4 * w4)  # noqa: E501


@njit(cache=True)
def _sums_int5(v, w, C, r, t, ni):  # pragma: no cover - compiled
    """The sums of `sums` for the interior cells, one per column j of t (m = 5)."""
    c00, c01, c02, c03, c04 = C[r, 0, 0], C[r, 0, 1], C[r, 0, 2], C[r, 0, 3], C[r, 0, 4]
    c10, c11, c12, c13, c14 = C[r, 1, 0], C[r, 1, 1], C[r, 1, 2], C[r, 1, 3], C[r, 1, 4]
    c20, c21, c22, c23, c24 = C[r, 2, 0], C[r, 2, 1], C[r, 2, 2], C[r, 2, 3], C[r, 2, 4]
    c30, c31, c32, c33, c34 = C[r, 3, 0], C[r, 3, 1], C[r, 3, 2], C[r, 3, 3], C[r, 3, 4]
    c40, c41, c42, c43, c44 = C[r, 4, 0], C[r, 4, 1], C[r, 4, 2], C[r, 4, 3], C[r, 4, 4]
    for j in range(ni):
        v0, v1, v2, v3, v4 = v[j], v[j + 1], v[j + 2], v[j + 3], v[j + 4]
        w0, w1, w2, w3, w4 = w[j], w[j + 1], w[j + 2], w[j + 3], w[j + 4]
        a0 = c00 * w0 + c01 * w1 + c02 * w2 + c03 * w3 + c04 * w4
        a1 = c10 * w0 + c11 * w1 + c12 * w2 + c13 * w3 + c14 * w4
        a2 = c20 * w0 + c21 * w1 + c22 * w2 + c23 * w3 + c24 * w4
        a3 = c30 * w0 + c31 * w1 + c32 * w2 + c33 * w3 + c34 * w4
        a4 = c40 * w0 + c41 * w1 + c42 * w2 + c43 * w3 + c44 * w4
        b1 = c10 * v0 + c11 * v1 + c12 * v2 + c13 * v3 + c14 * v4
        b2 = c20 * v0 + c21 * v1 + c22 * v2 + c23 * v3 + c24 * v4
        b3 = c30 * v0 + c31 * v1 + c32 * v2 + c33 * v3 + c34 * v4
        b4 = c40 * v0 + c41 * v1 + c42 * v2 + c43 * v3 + c44 * v4
        t[0, j] = a0 * (a0 + 0.16666666666666666 * a2 + 0.025 * a4) + a1 * (0.08333333333333333 * a1 + 0.025 * a3) + a2 * (0.0125 * a2 + 0.004464285714285714 * a4) + a3 * 0.002232142857142857 * a3 + a4 * 0.00043402777777777775 * a4  # noqa: E501
        t[1, j] = b1 * (a0 + 0.08333333333333333 * a2 + 0.0125 * a4) + b2 * (0.16666666666666666 * a1 + 0.025 * a3) + b3 * (0.25 * a0 + 0.0375 * a2 + 0.006696428571428571 * a4) + b4 * (0.05 * a1 + 0.008928571428571428 * a3)  # noqa: E501
        t[2, j] = a0 * (2.0 * a2 + a4) + a1 * 0.5 * a3 + a2 * (0.16666666666666666 * a2 + 0.175 * a4) + a3 * 0.075 * a3 + a4 * 0.026785714285714284 * a4  # noqa: E501
        t[3, j] = b3 * (6.0 * a0 + 0.5 * a2 + 0.075 * a4) + b4 * (2.0 * a1 + 0.3 * a3)
        t[4, j] = a0 * 24.0 * a4 + a2 * 2.0 * a4 + a4 * 0.3 * a4
        t[5, j] = b1 * (b1 + 0.5 * b3) + b2 * (0.3333333333333333 * b2 + 0.2 * b4) + b3 * 0.1125 * b3 + b4 * 0.03571428571428571 * b4  # noqa: E501
        t[6, j] = b1 * (2.0 * a2 + a4) + b2 * a3 + b3 * (0.5 * a2 + 0.45 * a4) + b4 * 0.3 * a3
        t[7, j] = b1 * 6.0 * b3 + b2 * 4.0 * b4 + b3 * 1.5 * b3 + b4 * 1.2 * b4
        t[8, j] = a2 * (4.0 * a2 + 4.0 * a4) + a3 * 3.0 * a3 + a4 * 1.8 * a4


@njit(cache=True)
def _flux_int5(v, w, G, Fv, Fw, nf, f0):  # pragma: no cover - compiled
    """The interior faces f0 + j of `step_into`, j = 0..nf-1 (m = 5)."""
    p0, p1, p2, p3, p4, p5 = G[0, 0, 0], G[0, 0, 1], G[0, 0, 2], G[0, 0, 3], G[0, 0, 4], G[0, 0, 5]
    q0, q1, q2, q3, q4, q5 = G[0, 1, 0], G[0, 1, 1], G[0, 1, 2], G[0, 1, 3], G[0, 1, 4], G[0, 1, 5]
    s0, s1, s2, s3, s4, s5 = G[1, 0, 0], G[1, 0, 1], G[1, 0, 2], G[1, 0, 3], G[1, 0, 4], G[1, 0, 5]
    t0, t1, t2, t3, t4, t5 = G[1, 1, 0], G[1, 1, 1], G[1, 1, 2], G[1, 1, 3], G[1, 1, 4], G[1, 1, 5]
    for j in range(nf):
        v0, v1, v2, v3, v4, v5 = v[j], v[j + 1], v[j + 2], v[j + 3], v[j + 4], v[j + 5]
        w0, w1, w2, w3, w4, w5 = w[j], w[j + 1], w[j + 2], w[j + 3], w[j + 4], w[j + 5]
        Fv[f0 + j] = (p0 * v0 + p1 * v1 + p2 * v2 + p3 * v3 + p4 * v4 + p5 * v5) + (q0 * w0 + q1 * w1 + q2 * w2 + q3 * w3 + q4 * w4 + q5 * w5)  # noqa: E501
        Fw[f0 + j] = (s0 * v0 + s1 * v1 + s2 * v2 + s3 * v3 + s4 * v4 + s5 * v5) + (t0 * w0 + t1 * w1 + t2 * w2 + t3 * w3 + t4 * w4 + t5 * w5)  # noqa: E501
# ---- end of generated block ----
# fmt: on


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
    return S0 + total / (2.0 * n_tension)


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
    ng = taus.shape[0]
    Tk[:] = 0.0
    Tk[0] = max(T, 0.0)
    _structure(S, gl, ds, n_tension, combs, law and T > 0.0, Tk, al, be, Gt)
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


@njit(cache=True)
def _advance(v, w, cv, cw, T, n0, n, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, lt, r, Ts, first_neg):  # noqa: E501  # pragma: no cover
    C, prods, Bw, eR, eL = lt[0], lt[1], lt[3], lt[4], lt[5]
    rows, nc = v.shape
    m = C.shape[0]
    sc = scratch(rows, nc, m, prods.shape[0], Bw.shape[0])
    S, A, t, te = sc[0], sc[1], sc[2], sc[3]
    du, di = distinct(ds)
    G, Gb = np.empty((du.shape[0], 2, 2, m + 1)), np.empty((du.shape[0], m + 1, 2, 2, m))
    sums(v, w, C, r, prods, Bw, A, t, te, S)
    ds_min = ds.min()
    starts = np.empty(nc, dtype=np.int64)
    for c in range(nc):
        starts[c] = min(max(c - r, 0), nc - m)
    done = n
    status = OK
    for i in range(n):
        c = math.sqrt(T) if T > 0.0 else 0.0
        if c * dt / ds_min > limit * (1.0 + 1e-12):
            done, status = i, UNSTABLE
            break
        step_into(v, w, T, (n0 + i) * dt, dt, ds, du, di, rate, True, n_tension, tabs, lt, r, G, Gb, sc)
        sums(v, w, C, r, prods, Bw, A, t, te, S)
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


def step(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, m, r) -> None:
    """One step in place (`ader_nb.step` for the order-m stencil with left shift r); tabs: `Ader._tabs`."""
    _step(v, w, T, t_star, dt, ds, rate, law, n_tension, tabs, tables(m, r), r)


def advance(v, w, cv, cw, m, r, T, n0, n, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, Ts, first_neg):
    """Steps n0 -> n0 + n with the tension law, as `ader_nb.advance` (same outputs and status codes);
    cv, cw get the coefficients of the final state."""
    return _advance(v, w, cv, cw, T, n0, n, dt, ds, rate, S0, n_tension, limit, n_pull, tabs, tables(m, r), r, Ts,
                    first_neg)  # fmt: skip


if __name__ == "__main__":
    print(generated_block(), end="")
