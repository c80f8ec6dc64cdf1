"""The reduced cable model as pure functions of node values (MODEL.md sections 2-4).

Per span n (s in [0, 1]): Y*_tt = T*(t) Y*_ss - 8 mu (eq 3.10), written with v = Y*_t + 8 mu t and
w = Y*_s as the hyperbolic system u_t + A u_s = 0, A = [[0, -T*], [-1, 0]] (eqs 3.12-3.15).
The spans are coupled only through the tension, uniform along the line (eq 3.18 for N = 2):

    T*(t) = S0 + (1/(2N)) sum_n integral_0^1 w_n^2 ds.

Arrays of node values have shape (N, M + 1): span index first, nodes s_j = j / M second.
Nothing here knows about a numerical scheme.
"""

from __future__ import annotations

import math

import numpy as np


def w2_segments(w: np.ndarray, ds: float) -> np.ndarray:
    """Integral of w^2 over each cell for the piecewise-linear interpolant of node values w.

    Exact for piecewise-linear w, hence exact for the static w0 = 8 s - 4: the steady state then
    has T* = mu to round-off (the trapezoid rule would leave T* off by 5e-4 at ds = 0.01).
    """
    a, b = w[..., :-1], w[..., 1:]
    return ds * (a * a + a * b + b * b) / 3.0


def tension_law(S0: float, w2_total: float, Lambda: float) -> float:
    """T* = S0 + w2_total / (2 Lambda), w2_total = sum_n integral w_n^2 (eq 3.18 for N spans; compiled:
    `physics_nb.tension`)."""
    return S0 + w2_total / (2.0 * Lambda)


def tension_star(S0: float, w2_per_span: np.ndarray, Lambda: float | None = None) -> float:
    """T* = S0 + (1/(2N)) sum_n integral w_n^2 (MODEL.md section 2); with spans of different lengths
    N is Lambda, the sum of their lengths in reference units (docs/sections.md)."""
    n = w2_per_span.shape[0] if Lambda is None else Lambda
    return float(tension_law(S0, np.sum(w2_per_span), n))


def wave_speed(T: float) -> float:
    """c = sqrt(T*) while taut; 0 when slack (T* <= 0: the cable carries no compression)."""
    return math.sqrt(T) if T > 0.0 else 0.0


def flux(vl, wl, vr, wr, T, c):
    """Godunov flux (F_v, F_w) of u_t + A u_s = 0, A = [[0, -T], [-1, 0]] (eq 3.12), between the states
    (vl, wl) and (vr, wr): A^2 = T I, so |A| = c I and F = A (uL + uR) / 2 - (c / 2) (uR - uL), with
    T = T+ and c = sqrt(T+) (no division by c). Arrays broadcast (compiled: `physics_nb.flux`)."""
    return -T * 0.5 * (wl + wr) - 0.5 * c * (vr - vl), -0.5 * (vl + vr) - 0.5 * c * (wr - wl)


def end_flux_left(vr, wr, b, T, c):
    """The span-end rule at s = 0 (eqs 4.46-4.62): v = b prescribed, the outgoing q+ = v + c w from the
    interior trace (vr, wr), so F_v = -T w* = -T wr - c (vr - b) and F_w = -b."""
    return -T * wr - c * (vr - b)


def end_flux_right(vl, wl, b, T, c):
    """The mirror image of `end_flux_left` at s = 1 (outgoing q- = -v + c w): F_v = -T wl - c (b - vl)."""
    return -T * wl - c * (b - vl)


def end_value(b_old, b_new, c, c_reg):
    """The value of v at a span end that a node step's w update sees (`physics_nb.end_value`): b^n while
    taut (c >= c_reg), b^{n+1/2} when slack (c = 0: free fall exact in time), blended by 1 - (c / c_reg)^2."""
    cm = np.maximum(c, c_reg)
    theta = np.where(cm > 0.0, 1.0 - (c / np.where(cm > 0.0, cm, 1.0)) ** 2, 1.0)
    return b_old + theta * 0.5 * (b_new - b_old)


def upwind_end(w_end, w_in, v_end, v_in, nu, r, jump):
    """The span-end rule on nodes (eq 4.51): w at s = 0 after an upwind step of the outgoing
    characteristic, nu = c dt/ds, r = dt/ds, jump = (b^{n+1} - b^n) / c (regularised); at s = 1 with -v
    and -jump."""
    return w_end + (nu * (w_in - w_end) + r * (v_in - v_end) - jump)


def reconstruct_Y(w: np.ndarray, ds: float) -> tuple[np.ndarray, np.ndarray]:
    """Y*(s) = integral_0^s w (Algorithm 1 step 6), trapezoid rule on the nodes.

    The exact dynamics keep integral_0^1 w = 0; a scheme may let it drift by O(truncation error).
    Y*(1) = 0 is restored by subtracting s * integral_0^1 w (a linear correction, i.e. a uniform
    shift of w). Returns (Y, drift) with drift = integral_0^1 w per span.
    """
    Y = np.zeros_like(w)
    Y[..., 1:] = np.cumsum(0.5 * ds * (w[..., 1:] + w[..., :-1]), axis=-1)
    drift = Y[..., -1].copy()
    s = np.linspace(0.0, 1.0, w.shape[-1])
    Y -= drift[..., None] * s
    return Y, drift


def reconstruct_X(
    w: np.ndarray,
    ds: float | np.ndarray,
    T: float,
    S0: float,
    w_across: np.ndarray | None = None,
    lengths: np.ndarray | None = None,
    sigma: np.ndarray | None = None,
) -> np.ndarray:
    """X*(s; n) from X*_s + w^2/2 = T* (Algorithm 1 step 8) with X*(0; 1) = 0 and the coupling
    X*(1; n) = X*(0; n + 1) + S0. With the tension law this gives X*(1; N) = S0, the fixed far end.
    With out-of-plane motion (`solver.model.forcing`) w^2 is Y*_s^2 + Z*_s^2, w_across = Z*_s.
    Spans of different lengths (docs/sections.md): ds per row (a column), span n covers
    x* in [0, lengths[n]] and the coupling offset is sigma[n].
    """
    n_spans, n_nodes = w.shape
    s = np.linspace(0.0, 1.0, n_nodes)
    half_w2 = np.zeros_like(w)
    segs = w2_segments(w, ds) if w_across is None else w2_segments(w, ds) + w2_segments(w_across, ds)
    half_w2[:, 1:] = 0.5 * np.cumsum(segs, axis=-1)
    x = s[None, :] if lengths is None else lengths[:, None] * s[None, :]
    X = T * x - half_w2
    start = 0.0
    for n in range(n_spans):
        X[n] += start
        start = X[n, -1] - (S0 if sigma is None else sigma[n])
    return X


def trapezoid_total(dens: np.ndarray, ds: float | np.ndarray) -> float:
    """sum over rows of the trapezoid rule on the nodes; ds a scalar or a column (rows, 1)."""
    if np.ndim(ds) == 0:
        return float(ds * (np.sum(dens) - 0.5 * np.sum(dens[:, 0] + dens[:, -1])))
    per_row = np.sum(dens, axis=1) - 0.5 * (dens[:, 0] + dens[:, -1])
    return float(np.sum(np.ravel(ds) * per_row))


def energy_star(
    v: np.ndarray,
    Y: np.ndarray,
    T: float,
    mu: float,
    t_star: float,
    ds,
    Lambda: float | None = None,
    rho: np.ndarray | None = None,
) -> float:
    """E = sum_n integral ((1/2) Y*_t^2 + 8 mu Y*) ds + (N/2) T+^2 (MODEL.md section 3); with spans of
    different lengths ds per row (a column) and N -> Lambda (docs/sections.md); with a mass ratio rho per row
    the kinetic and potential energy of row n carry rho_n (docs/ice_shedding.md section 4).

    Conserved by the continuous model; Y*_t = v - 8 mu t. Trapezoid rule on the nodes.
    """
    Yt = v - 8.0 * mu * t_star
    dens = 0.5 * Yt * Yt + 8.0 * mu * Y
    if rho is not None:
        dens = np.asarray(rho, dtype=float)[:, None] * dens
    integral = trapezoid_total(dens, ds)
    Tp = max(T, 0.0)
    n = v.shape[0] if Lambda is None else Lambda
    return float(integral + 0.5 * n * Tp * Tp)


#: Width of the strip next to a support, as a fraction of the span, over which `end_slopes` measures the slope
#: (mirror of `physics_nb.STRIP`).
STRIP = 0.1


def strip_nodes(M: int) -> int:
    """K, the nodes (cells) of one strip on a span of M cells: STRIP M rounded, at most M // 2 (0: the end node)."""
    return min(int(STRIP * M + 0.5), M // 2)


def strip_weights(K: int) -> np.ndarray:
    """The weights of nodes 0..2K from a support in w~ = (3 m1 - m2) / 2 (`end_slopes`): 3/4, 3/2, ..., 3/2,
    1/2, -1/2, ..., -1/2, -1/4, all / K (compiled: `physics_nb.strip_slope`); K = 0: [1]."""
    if K == 0:
        return np.ones(1)
    out = np.empty(2 * K + 1)
    out[0], out[1:K], out[K], out[K + 1 : 2 * K], out[2 * K] = 0.75, 1.5, 0.5, -0.5, -0.25
    return out / K


def end_slopes(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The end slopes w~(0), w~(1) of every row of node values w (rows, M + 1) that the support pull takes.

    The slope w(0) itself sits where the kinks from the supports arrive: a scheme smears a kink over a few
    cells and overshoots there, so the pull T+ (w(1; k) - w(0; k + 1)) does not converge with the grid, and
    the unloaded-string flag it gave moved by 0.25 s between schemes (issue 19). w~ measures the slope over
    the strip of width 2 delta (delta = STRIP = 0.1 of the span, K = delta M cells) next to the support, from
    the means m1, m2 of the piecewise-linear w of the nodes over [0, delta] and [delta, 2 delta]:

        w~(0) = (3 m1 - m2) / 2 = (4 Y*(delta) - Y*(2 delta)) / (2 delta),

    the one-sided second-order difference of the cable's height Y* = integral w (trapezoid rule on the nodes,
    as the frames draw it) at the support, mirrored at s = 1. It is exact for linear w, so the static state
    of any span (w = 8 s - 4, or the parabola of a span of another length) gives the exact pull, m g L per inner
    support of the thesis line. What it means physically: integrating Y*_tt = T* w_s - 8 mu from the support,

        T* w~(0) = T* w(0) + integral_0^{2 delta} kappa(s) Y*_tt ds,
        kappa = 1 - 3 s / (2 delta) on [0, delta],  -1 + s / (2 delta) on [delta, 2 delta]  (integral 0),

    so T+ (w~(1; k) - w~(0; k + 1)) is the net vertical force of the cable on the clamp less a weighted
    inertia force of the 2 delta L of cable on each side, with weights of zero sum: no weight of the pieces
    enters (the weight term 8 mu s is linear and drops out), it is exact wherever the acceleration is
    uniform over the strips (at rest, in free fall) and otherwise the clamp force smoothed over the time a
    wave takes to cross the strips (2 delta / c). It is an integral of w, so it converges as the grid
    refines, in every scheme (the node values are the scheme's own: upwind's state, ADER's reconstruction
    at the nodes, modal's series); delta = 0.1 was chosen by measurement (docs/numerics.md, "Support pull").
    The frames (`tower_loads_N`, `solver.run.frame_nb`), the CSV and the flag all take this one quantity.
    Spans of fewer than 5 cells fall back to w at the end node (K = 0).
    """
    n1 = w.shape[-1]
    q = strip_weights(strip_nodes(n1 - 1))
    return w[..., : q.size] @ q, w[..., ::-1][..., : q.size] @ q


def tower_loads_N(
    w: np.ndarray, w_across: np.ndarray | None, T: float, swing_deg: np.ndarray, T_ref: float, pull_scale: float
) -> np.ndarray:
    """(N + 1, 3) loads of the cable on each tower of a section of N spans [N] (compiled: `frame_nb`): vertical
    (down +), longitudinal (+x, along the line), transverse (+y, downwind). w (N, M + 1): node slopes of the
    vertical rows, w_across those across the line (3-D runs; None: no transverse load); swing_deg (N - 1,) the
    strings' swing; pull_scale = T_ref eps (the physical slope is dz/dx = eps w, MODEL.md section 2a).

    Tower k takes the end slopes w~ (`end_slopes`) of span k - 1 at s = 1 and span k at s = 0 (a dead-end tower
    only one): vertical T+ (w~(1; k - 1) - w~(0; k)) - the support pull (MODEL.md 2a) at an inner tower,
    half a span's weight at an end tower at rest; transverse the same with the across slopes, negated (a cable
    blown to +y pulls its towers to +y). Longitudinal: the horizontal tension T+ T_ref into the line at the
    dead ends (+ at tower 0, - at tower N), V tan(swing) at a suspension tower (the string is in equilibrium:
    it carries the vertical load V and turns it by its swing)."""
    N = w.shape[0]
    Tp = max(T, 0.0)
    w0, w1 = end_slopes(w)
    out = np.zeros((N + 1, 3))
    out[:, 0] = Tp * (np.concatenate([[0.0], w1]) - np.concatenate([w0, [0.0]])) * pull_scale
    if w_across is not None:
        y0, y1 = end_slopes(w_across)
        out[:, 2] = -Tp * (np.concatenate([[0.0], y1]) - np.concatenate([y0, [0.0]])) * pull_scale
    out[0, 1], out[N, 1] = Tp * T_ref, -Tp * T_ref
    out[1:N, 1] = out[1:N, 0] * np.tan(np.radians(swing_deg))
    return out


def tension_bound_star(
    E: float,
    T0: float,
    n_spans: int,
    mu: float,
    S0: float,
    lengths: np.ndarray | None = None,
    rho: np.ndarray | None = None,
) -> float:
    """Largest tension the energy E allows the exact dynamics to reach from a state of tension T0.

    With Y(0) = Y(1) = 0, Poincare gives |integral Y_n| <= ||w_n|| / pi, and Cauchy-Schwarz with
    the tension law gives sum_n ||w_n|| <= N sqrt(2 (T - S0)). Hence
    E / N >= T+^2 / 2 - (8 mu / pi) sqrt(2 (T - S0)) at every instant; the bound is the largest T
    where equality holds (the state's own T0 satisfies the inequality, so a root lies above it).
    Used to choose a time step that stays stable for the whole run. Spans of lengths lambda_n
    (docs/sections.md): |int Y_n| <= lambda_n^(3/2) ||w_n|| / pi, so N -> Lambda = sum lambda and
    the square root gains the factor sum lambda^3 / Lambda; with mass ratios rho_n (E then the energy with
    rho), sum rho^2 lambda^3 / Lambda (docs/ice_shedding.md section 4).

    Solved in closed form: with T = S0 + u^2 / 2 (u >= 0) equality is the quartic
    u^4 / 8 + S0 u^2 / 2 - k u + S0^2 / 2 - e = 0 (k = 8 mu / pi, e = E / N), whose largest real root
    (polished by Newton's method) is the largest T >= S0; below S0 (only where S0 > 0) the root is
    sqrt(2 e).
    """
    if rho is not None:  # a mass ratio per span (docs/ice_shedding.md section 4): sum lambda^3 -> sum rho^2 lambda^3
        lam = np.ones(n_spans) if lengths is None else np.asarray(lengths, dtype=float)
        r2 = np.asarray(rho, dtype=float) ** 2
        e, k = E / np.sum(lam), 8.0 * mu / math.pi * math.sqrt(np.sum(r2 * lam**3) / np.sum(lam))
    elif lengths is None:
        e, k = E / n_spans, 8.0 * mu / math.pi
    else:
        lam = np.asarray(lengths, dtype=float)
        e, k = E / np.sum(lam), 8.0 * mu / math.pi * math.sqrt(np.sum(lam**3) / np.sum(lam))

    def f(T: float) -> float:
        Tp = max(T, 0.0)
        return 0.5 * Tp * Tp - k * math.sqrt(2.0 * max(T - S0, 0.0)) - e

    lo = max(T0, 0.0)
    if f(lo) > 0.0:  # round-off at the state's own tension
        return lo
    roots = np.roots([0.125, 0.0, 0.5 * S0, -k, 0.5 * S0 * S0 - e])
    real = [r.real for r in roots if abs(r.imag) <= 1e-7 * max(1.0, abs(r)) and r.real >= 0.0]
    if real:
        u = max(real)
        for _ in range(3):
            slope = (0.5 * u * u + S0) * u - k
            if slope == 0.0:
                break
            u -= (((0.125 * u * u + 0.5 * S0) * u - k) * u + 0.5 * S0 * S0 - e) / slope
        if S0 + 0.5 * u * u >= lo:
            return float(S0 + 0.5 * u * u)
    return math.sqrt(2.0 * e)
