"""The cable model's physics as compiled functions, each written once: every compiled kernel calls these.

The numpy mirrors (the reference, `GALLOP_KERNELS=numpy`) are in `solver.model.cable` (tension law, wave
speed, fluxes, span ends, support pull) and `solver.model.aero` / `solver.model.forcing` (the force). All
are `inline="always"`: a kernel that calls them compiles to the same loop as one that spells them out.

- Tension law (MODEL.md section 2, eq 3.18 for N spans): T* = S0 + sum_n int w_n^2 / (2 Lambda), Lambda = N
  for equal spans, the sum of the spans' lengths in reference units otherwise (docs/sections.md). Each
  scheme integrates w^2 over its own representation; the law is this function.
- Wave speed c = sqrt(T*) while taut, 0 when slack (MODEL.md section 4).
- Interior flux: the Godunov flux of u_t + A u_s = 0, u = (v, w), A = [[0, -T], [-1, 0]] (eq 3.12); A^2 = T I,
  so |A| = c I and F(uL, uR) = A (uL + uR) / 2 - (c / 2) (uR - uL) (never divides by c).
- Span ends (eqs 4.46-4.62, one rule at every end): v = b(t) prescribed, the outgoing characteristic
  (q+ = v + c w at s = 0, q- = -v + c w at s = 1) from the interior: F_v = -T w - c (v - b) at s = 0,
  -T w - c (b - v) at s = 1, F_w = -b. The upwind scheme's node form of the same rule is `upwind_end`, with
  the end value its w update sees from `end_value`.
- Support pull (MODEL.md section 2a): T+ (w~(1; k) - w~(0; k + 1)), w~ the span's end slope measured over the
  strip of 2 STRIP of its length next to the support (`end_slope`; why: `solver.model.cable.end_slopes`).
- Aerodynamic force (quasi-steady, `solver.model.aero`) and damping (`solver.model.forcing`): `forces` at
  many points at once (the loops vectorise; measured 8 ns a point against 17-30 ns for a scalar search
  and libm's atan2 a point, bench/forces_bench.py), `atan2` branch-free (Cephes).
"""

from __future__ import annotations

import math

from numba import njit

#: Status codes of the compiled run (`solver.run.compiled_loop.run`).
OK, UNSTABLE, NONFINITE, SLACK = 0, 1, 2, 3
#: Kinds of aerodynamic coefficient sets (`solver.model.forcing.Forcing.nb_args`).
NONE, TABLE, POLYNOMIAL = 0, 1, 2


# -- the tension law, wave speed, support pull ------------------------------------------------------
@njit(cache=True, inline="always")
def tension(S0, w2_total, Lambda):  # pragma: no cover - compiled
    """T* = S0 + w2_total / (2 Lambda), w2_total = sum over the tension rows of int w^2 (eq 3.18)."""
    return S0 + w2_total / (2.0 * Lambda)


@njit(cache=True, inline="always")
def wave_speed(T):  # pragma: no cover - compiled
    """c = sqrt(T*) while taut; 0 when slack (T* <= 0)."""
    return math.sqrt(T) if T > 0.0 else 0.0


@njit(cache=True, inline="always")
def pull(T, w_right_end, w_left_next):  # pragma: no cover - compiled
    """Net downward pull on an inner support, T+ (w~(1; k) - w~(0; k + 1)) (negative: string unloaded), from the
    end slopes w~ of the two spans (`end_slope`)."""
    return max(T, 0.0) * (w_right_end - w_left_next)


#: Width of the strip next to a support, as a fraction of the span, over which the end slope of the support pull is
#: measured (`end_slope`; the numpy mirror `solver.model.cable.STRIP` must equal it).
STRIP = 0.1


@njit(cache=True, inline="always")
def strip_nodes(M):  # pragma: no cover - compiled
    """K, the nodes (cells) of one strip on a span of M cells: STRIP M rounded, at most M // 2 (0: the end node)."""
    return min(int(STRIP * M + 0.5), M // 2)


@njit(cache=True, inline="always")
def range_sum(x, lo, hi):  # pragma: no cover - compiled
    """x[lo] + ... + x[hi - 1] of a 1-D array, in four running sums (the additions do not wait on each other)."""
    a0 = a1 = a2 = a3 = 0.0
    j = lo
    while j + 4 <= hi:
        a0 += x[j]
        a1 += x[j + 1]
        a2 += x[j + 2]
        a3 += x[j + 3]
        j += 4
    while j < hi:
        a0 += x[j]
        j += 1
    return (a0 + a1) + (a2 + a3)


@njit(cache=True, inline="always")
def strip_slope(x, K, right):  # pragma: no cover - compiled
    """w~ = (3 m1 - m2) / 2 of the node values x (1-D) at its first node (right False) or its last, m1 and m2 the
    means of the piecewise-linear x over nodes 0..K and K..2K from that end (trapezoid rule; K = 0: the end node):
    the weights 3/4, 3/2, ..., 3/2, 1/2, -1/2, ..., -1/2, -1/4, all / K, of `cable.strip_weights`, the runs of
    equal weight summed as `range_sum`."""
    n1 = x.shape[0]
    if K == 0:
        return x[n1 - 1] if right else x[0]
    if right:  # node j from the support is x[n1 - 1 - j]: nodes a..b-1 are x[n1 - b : n1 - a]
        e0, eK, e2K = x[n1 - 1], x[n1 - 1 - K], x[n1 - 1 - 2 * K]
        s1, s2 = range_sum(x, n1 - K, n1 - 1), range_sum(x, n1 - 2 * K, n1 - 1 - K)
    else:
        e0, eK, e2K = x[0], x[K], x[2 * K]
        s1, s2 = range_sum(x, 1, K), range_sum(x, K + 1, 2 * K)
    return (0.75 * e0 + 1.5 * s1 + 0.5 * eK - 0.5 * s2 - 0.25 * e2K) / K


@njit(cache=True, inline="always")
def end_slope(w, i, right):  # pragma: no cover - compiled
    """w~ of row i of node values w (rows, M + 1) at s = 0 (right False) or s = 1 (`cable.end_slopes`)."""
    return strip_slope(w[i], strip_nodes(w.shape[1] - 1), right)


# -- fluxes and span ends -------------------------------------------------------------------------
@njit(cache=True, inline="always")
def flux(vl, wl, vr, wr, T, c):  # pragma: no cover - compiled
    """Godunov flux (F_v, F_w) at a face between states (vl, wl) and (vr, wr); T = T+, c = sqrt(T+)."""
    return -T * 0.5 * (wl + wr) - 0.5 * c * (vr - vl), -0.5 * (vl + vr) - 0.5 * c * (wr - wl)


@njit(cache=True, inline="always")
def end_flux_left(vr, wr, b, T, c):  # pragma: no cover - compiled
    """F_v at s = 0 from the interior trace (vr, wr) and the end value v = b (F_w there is -b)."""
    return -T * wr - c * (vr - b)


@njit(cache=True, inline="always")
def end_flux_right(vl, wl, b, T, c):  # pragma: no cover - compiled
    """F_v at s = 1 from the interior trace (vl, wl) and the end value v = b (F_w there is -b)."""
    return -T * wl - c * (b - vl)


@njit(cache=True, inline="always")
def end_value(b_old, b_new, c, c_reg):  # pragma: no cover - compiled
    """The value of v at a span end that a node step's w update sees: b^n while taut (c >= c_reg, the
    characteristic rule, eq 4.51, carries the change of b through its jump term), b^{n+1/2} when slack
    (c = 0: free fall, w_t = v_s, exact in time for the linear b = 8 mu t), blended by 1 - (c / c_reg)^2
    in between, as the jump term's regularised 1/c is."""
    cm = max(c, c_reg)
    return b_old + (1.0 - (c / cm) ** 2) * 0.5 * (b_new - b_old) if cm > 0.0 else 0.5 * (b_old + b_new)


@njit(cache=True, inline="always")
def upwind_end(w_end, w_in, v_end, v_in, nu, r, jump):  # pragma: no cover - compiled
    """The span-end rule on nodes (eq 4.51): w at s = 0 after a step, from the end node and its neighbour,
    nu = c dt/ds, r = dt/ds, jump = (b^{n+1} - b^n) / c regularised; at s = 1 call it with -v and -jump."""
    return w_end + (nu * (w_in - w_end) + r * (v_in - v_end) - jump)


# -- the aerodynamic force and damping --------------------------------------------------------------
# atan by Cephes' `atan` (S. L. Moshier): reduction to |x| <= 0.66 (tan(3 pi/8) < |x|: pi/2 - atan(1/|x|),
# 0.66 < |x|: pi/4 + atan((|x| - 1)/(|x| + 1))), then x + x z P(z)/Q(z), z = x^2; relative error < 2.3e-16.
# Written with selects only, so a loop over points vectorises (libm's atan2 is a scalar call).
_T3P8 = 2.41421356237309504880
_MOREBITS = 6.123233995736765886130e-17
_P0, _P1, _P2 = -8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1
_P3, _P4 = -1.228866684490136173410e2, -6.485021904942025371773e1
_Q0, _Q1, _Q2 = 2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2
_Q3, _Q4 = 4.853903996359136964868e2, 1.945506571482613964425e2


@njit(cache=True, inline="always", error_model="numpy")
def _atan(x):  # pragma: no cover - compiled
    ax = abs(x)
    big = ax > _T3P8
    mid = ax > 0.66
    xr = -1.0 / ax if big else ((ax - 1.0) / (ax + 1.0) if mid else ax)
    y0 = 0.5 * math.pi if big else (0.25 * math.pi if mid else 0.0)
    corr = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = xr * xr
    num = (((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4
    den = ((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4
    z = z * num / den
    z = xr * z + xr
    r = y0 + (z + corr)
    return -r if x < 0.0 else r


@njit(cache=True, inline="always", error_model="numpy")
def atan2(y, x):  # pragma: no cover - compiled
    """math.atan2(y, x) to rounding for finite y, x: atan(y / x), +-pi for x < 0 (the sign of y), 0 at (0, 0)."""
    t = _atan(y / x)
    t = t + math.copysign(math.pi, y) if x < 0.0 else t
    return 0.0 if (y == 0.0 and x == 0.0) else t


@njit(cache=True, inline="always")
def _piece(xs, a, top):  # pragma: no cover - compiled
    """The table piece of a (x0 <= a <= xK): the largest lo <= top with xs[lo] <= a."""
    lo = 0
    while lo < top and xs[lo + 1] <= a:
        lo += 1
    return lo


@njit(cache=True, inline="always")
def _poly(c, lo, s):  # pragma: no cover - compiled
    """Piece lo of a scipy PPoly (coefficients c[K, pieces]) at s, summed from the lowest power as PPoly does."""
    res = 0.0
    z = 1.0
    K = c.shape[0]
    for kp in range(K):
        res = res + c[K - kp - 1, lo] * z * 1.0
        if kp < K - 1:
            z *= s
    return res


@njit(cache=True, inline="always")
def _horner(p, x):  # pragma: no cover - compiled
    """numpy's polyval order of a polynomial of ascending coefficients p."""
    r = p[p.size - 1]
    for i in range(p.size - 2, -1, -1):
        r = p[i] + r * x
    return r


@njit(cache=True, error_model="numpy")
def forces(Y, Z, FY, FZ, A, SP, aero, prm):  # pragma: no cover - compiled
    """FY, FZ = the dynamic aerodynamic accelerations (f_y - f_y0, f_z - f_z0), scaled, at the scaled
    velocities Y = Z*_t (across) and Z = Y*_t (vertical) of flat arrays (`Forcing.accelerations`); A, SP
    scratch of the same size. aero = (kind, xs, ccl, ccd, pcl, pcd), prm = (alpha_ref, U, rho, d, alpha0,
    c*, velocity scale, force scale, f_y0, f_z0) (`Forcing.nb_args`). The relative wind V_r = (U - y, -z)
    (scaled to m/s), alpha = alpha0 + atan2(V_rz, V_ry) clamped to the table, f = (rho d / 2) |V_r| (C_D V_r
    + C_L V_r rotated). A table's pieces (at most 16 spanned by the angles) are each evaluated at every
    point and taken where the angle is past its first knot (the same piece as a search per point; loops
    that vectorise); wider ranges search per point."""
    kind, xs, ccl, ccd, pcl, pcd = aero
    alpha_ref, U, rho, d, alpha0, c_star, vel_scale, force_scale, fy0, fz0 = prm
    n = Y.size
    if kind == NONE or not U > 0.0:
        for p in range(n):
            FY[p] = 0.0
            FZ[p] = 0.0
        return
    qd = 0.5 * rho * d
    x0, xK = (xs[0], xs[xs.size - 1]) if kind == TABLE else (-math.inf, math.inf)
    for p in range(n):
        vry = U - vel_scale * Y[p]
        vrz = -(vel_scale * Z[p])
        SP[p] = math.sqrt(vry * vry + vrz * vrz)
        A[p] = min(max(alpha0 + atan2(vrz, vry), x0), xK)
    if kind == POLYNOMIAL:
        for p in range(n):
            FY[p], FZ[p] = _horner(pcl, A[p] - alpha_ref), _horner(pcd, A[p] - alpha_ref)
    else:
        top = xs.size - 2
        a_min, a_max = xK, x0
        for p in range(n):
            a_min = min(a_min, A[p])
            a_max = max(a_max, A[p])
        lo_min, lo_max = _piece(xs, a_min, top), _piece(xs, a_max, top)
        if ccl.shape[0] == 4 and lo_max - lo_min < 16:  # cubic pieces, `_poly` unrolled
            for j in range(lo_min, lo_max + 1):
                xj = xs[j]
                l3, l2, l1, l0 = ccl[3, j], ccl[2, j], ccl[1, j], ccl[0, j]
                d3, d2, d1, d0 = ccd[3, j], ccd[2, j], ccd[1, j], ccd[0, j]
                first = j == lo_min
                for p in range(n):
                    a = A[p]
                    s = a - xj
                    z2 = s * s
                    z3 = z2 * s
                    cl = ((l3 + l2 * s) + l1 * z2) + l0 * z3
                    cd = ((d3 + d2 * s) + d1 * z2) + d0 * z3
                    take = first or a >= xj
                    FY[p] = cl if take else FY[p]  # C_L, C_D for now
                    FZ[p] = cd if take else FZ[p]
        else:
            inv_h = (xs.size - 1) / (xK - x0)
            for p in range(n):
                a = A[p]
                lo = min(max(int((a - x0) * inv_h), 0), top)  # a guess for equal spacing, then moved
                while lo > 0 and xs[lo] > a:
                    lo -= 1
                while lo < top and xs[lo + 1] <= a:
                    lo += 1
                s = a - xs[lo]
                FY[p], FZ[p] = _poly(ccl, lo, s), _poly(ccd, lo, s)
    for p in range(n):
        vry = U - vel_scale * Y[p]
        vrz = -(vel_scale * Z[p])
        cl, cd = FY[p], FZ[p]
        q = qd * SP[p]
        FY[p] = q * (cd * vry - cl * vrz) * force_scale - fy0
        FZ[p] = q * (cd * vrz + cl * vry) * force_scale - fz0


@njit(cache=True, inline="always")
def damping(u, c_star):  # pragma: no cover - compiled
    """The structural damping acceleration -c* u at the scaled velocity u."""
    return -c_star * u


@njit(cache=True, inline="always")
def source(y, z, fy, fz, c_star):  # pragma: no cover - compiled
    """The sources of the v equations at velocities (y, z) = (Z*_t, Y*_t) with the dynamic aerodynamic
    accelerations (fy, fz) of `forces`: (S across, S vertical, power density of the dynamic force, damping
    loss density) (`Forcing.point_source`)."""
    dy, dz = damping(y, c_star), damping(z, c_star)
    return fy + dy, fz + dz, fy * y + fz * z, -(dy * y + dz * z)
