"""The unrolled interior loops of `ader_lin_nb` (m in GENERATED), generated from `ader_lin_nb.tables` by
`_source`: `python -m solver.schemes.ader_lin_loops_nb` prints the block (tests/solver/schemes/test_ader_lin.py
checks it is up to date). Unrolling the stencil lets the loops over cells and faces vectorise."""

from __future__ import annotations

from numba import njit

#: Orders with generated interior loops; other m run `ader_lin_nb`'s loops over the stencil.
GENERATED = (2, 4, 5)


def _source(m: int) -> str:
    """Source of `_sums_int{m}` and `_flux_int{m}`: the interior loops with the stencil unrolled, so that
    they vectorise (the block between the markers below is this text for m in GENERATED)."""
    from solver.schemes.ader_lin_nb import tables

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
# ---- generated block: `python -m solver.schemes.ader_lin_loops_nb` prints it (`generated_block`) ----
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


if __name__ == "__main__":
    print(generated_block(), end="")
