"""ADER finite-volume step for u_t + A(t) u_s = 0, u = (v, w), A = [[0, -T], [-1, 0]] (thesis 4.3).

Cell averages are advanced by the finite-volume update (eq 4.13)

    ubar_i^{n+1} = ubar_i^n - dt/ds (F_{i+1/2} - F_{i-1/2}),  F = (1/dt) int_0^dt A(tau) u(s_{i+1/2}, tau) dtau.

1. Reconstruction: a polynomial p_i of degree m - 1 per cell and component (`reconstruct.py`).
2. Cauchy-Kovalevskaya predictor, cell by cell: the time derivatives of u as polynomials in s. For a
   constant A this is eq 4.26, d^k u/dt^k = (-A)^k d^k u/ds^k. On the cable A depends on T*(t), so the
   Leibniz rule gives (MODEL.md section 5; A^(j) = [[0, -T^(j)], [0, 0]] for j >= 1)

       d^{k+1} v/dt^{k+1} = sum_{j=0}^{k} C(k, j) T^(j) d/ds d^{k-j} w/dt^{k-j},
       d^{k+1} w/dt^{k+1} = d/ds d^k v/dt^k,

   and the time derivatives of the tension come from the tension law itself,
   T^(k) = (1/(2N)) sum_n int sum_a C(k, a) (d^a w/dt^a)(d^{k-a} w/dt^{k-a}) ds, which needs w's time
   derivatives only up to order k: the recursion is explicit (T' = (1/N) sum int w v_s, as in
   MODEL.md). Hence the predictor, and T(tau) = sum_k T^(k) tau^k / k!, are of order m in time.
3. Flux: the predictor's traces at both sides of each face, at m Gauss-Legendre times in the step,
   go into the exact (Godunov) Riemann solver of the frozen system. Because A^2 = T I, |A| = c I and

       F(uL, uR) = A (uL + uR) / 2 - (c / 2) (uR - uL),   c = sqrt(max(T, 0)),

   which never divides by c. For a constant A this equals the flux of the thesis's eq 4.29 with the
   flux matrix restored (MODEL.md section 5): A sum_k (-A)^k u_G^(k) dt^k / (k+1)!.
4. Span ends (thesis eqs 4.46-4.62, one rule at every end): v = vb(t) is prescribed and the outgoing
   characteristic comes from the predictor's interior trace, q+ = v + c w at s = 0 and q- = -v + c w
   at s = 1. The v-flux -T w* then needs c w* only: at s = 0, c w* = c wR + vR - vb, so
   F = (-c^2 wR - c (vR - vb), -vb); the mirror image at s = 1. No 1/c: in the slack limit the end
   simply holds v = vb. The predictor's trace is a Taylor expansion of the solution at the corner,
   so the end keeps the interior order wherever the solution is smooth there.
Slack: T <= 0 means c = 0 and A = [[0, 0], [-1, 0]] (free fall, w_t = v_s); a predicted T(tau) that
crosses zero inside a step is clipped at the Gauss times.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from math import comb, factorial

import numpy as np

from solver.model.cable import end_flux_left, end_flux_right, flux
from solver.schemes.reconstruct import derivative, evaluate, per_row


@cache
def gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def cell_integral(f: np.ndarray, g: np.ndarray, ds: float | np.ndarray) -> np.ndarray:
    """int over every cell of f g for values at the cells' m Gauss points (last axis), summed over
    cells (second-to-last axis): one value per row (ds a scalar or one cell size per row)."""
    _, wq = gauss(f.shape[-1])
    return ds * np.einsum("...ig,...ig,g->...", f, g, wq)


def predictor(
    coef_v: np.ndarray,
    coef_w: np.ndarray,
    T: float,
    ds: float | np.ndarray,
    tension_rate: Callable[[list[np.ndarray], int], float] | None,
    source_k: list[np.ndarray] | None = None,
    ir: np.ndarray | None = None,
) -> tuple[list[np.ndarray], list[np.ndarray], list[float]]:
    """Cauchy-Kovalevskaya time derivatives (k = 0..m-1) of v and w as polynomial coefficients, and
    T^(k). `tension_rate(W, k)` returns T^(k) from the w-derivatives W[0..k]; None: constant T.
    `source_k[k]`: the k-th time derivative of a source of the v equation, v_t = T w_s + S, as
    polynomial coefficients (`ader_source`); None: no source. `ir`: 1 / rho per row (docs/ice_shedding.md:
    v_t = (T / rho) w_s, so every T^(j) of a row is divided by its rho); None: rho = 1."""
    m = coef_v.shape[-1]
    Tp = max(T, 0.0)
    V, W, Tk = [coef_v], [coef_w], [Tp]
    for k in range(m - 1):
        if k >= 1:
            Tk.append(tension_rate(W, k) if (tension_rate is not None and T > 0.0) else 0.0)
        if ir is None:
            dv = sum(comb(k, j) * Tk[j] * derivative(W[k - j], ds) for j in range(k + 1) if Tk[j] != 0.0)
        else:
            col = ir.reshape((-1,) + (1,) * (coef_v.ndim - 1))
            dv = sum((comb(k, j) * Tk[j] * col) * derivative(W[k - j], ds) for j in range(k + 1) if Tk[j] != 0.0)
        if source_k is not None:
            dv = dv + source_k[k]
        V.append(dv if isinstance(dv, np.ndarray) else np.zeros_like(coef_v))
        W.append(derivative(V[k], ds))
    if m >= 2:
        Tk.append(tension_rate(W, m - 1) if (tension_rate is not None and T > 0.0) else 0.0)
    return V, W, Tk


def face_series(D: list[np.ndarray], x: float, taus: np.ndarray) -> np.ndarray:
    """Predictor at local coordinate x (+1/2 right face, -1/2 left face) and times taus: (..., n, g)."""
    vals = np.stack([evaluate(d, x) for d in D], axis=-1)  # (..., n, k)
    k = np.arange(len(D))
    tpow = taus[None, :] ** k[:, None] / np.array([factorial(int(j)) for j in k])[:, None]  # (k, g)
    return vals @ tpow


def step(
    v: np.ndarray,
    w: np.ndarray,
    coef_v: np.ndarray,
    coef_w: np.ndarray,
    T: float,
    dt: float,
    ds: float | np.ndarray,
    periodic: bool,
    vb: Callable[[np.ndarray], np.ndarray] | None = None,
    tension_rate: Callable[[list[np.ndarray], int], float] | None = None,
    source_predictor: Callable | None = None,
    rho: np.ndarray | None = None,
) -> None:
    """Advance cell averages v, w (rows x cells, in place) by one ADER step of order m (the number
    of polynomial coefficients). `vb(tau)` is the end value of v at times t^n + tau (bounded grids).
    `source_predictor(coef_v, coef_w, T, ds, dt, tension_rate)`: a predictor with a source of the v
    equation, returning (V, W, T^(k), space-time average of the source per cell) (`ader_source`).
    `rho` (rows,): the rows' mass ratios (docs/ice_shedding.md): T / rho and c = sqrt(T+ / rho) per row in the
    predictor, the fluxes and the span ends; None: rho = 1 (no source predictor with rho)."""
    m = coef_v.shape[-1]
    S_bar = None
    ir = None if rho is None else 1.0 / rho
    if source_predictor is None:
        V, W, Tk = predictor(coef_v, coef_w, T, ds, tension_rate, ir=ir)
    else:
        V, W, Tk, S_bar = source_predictor(coef_v, coef_w, T, ds, dt, tension_rate)
    taus, wt = gauss(m)
    taus = taus * dt
    Tg = np.maximum(sum(Tk[k] * taus**k / factorial(k) for k in range(len(Tk))), 0.0)  # (g,)
    cg = np.sqrt(Tg)
    Tge, cge = Tg, cg  # at the span ends: (g,), or (rows, g) with rho
    if rho is not None:
        Tge, cge = Tg[None, :] * ir[:, None], cg[None, :] / np.sqrt(rho)[:, None]
        Tg, cg = Tge[:, None, :], cge[:, None, :]  # (rows, 1, g) against the faces' (rows, n - 1, g)
    vR_face, wR_face = face_series(V, 0.5, taus), face_series(W, 0.5, taus)  # right faces of cells
    vL_face, wL_face = face_series(V, -0.5, taus), face_series(W, -0.5, taus)  # left faces
    if periodic:
        vl, wl = vR_face, wR_face  # face i+1/2: left state from cell i
        vr, wr = np.roll(vL_face, -1, axis=-2), np.roll(wL_face, -1, axis=-2)  # right state: cell i+1
    else:
        vl, wl = vR_face[..., :-1, :], wR_face[..., :-1, :]
        vr, wr = vL_face[..., 1:, :], wL_face[..., 1:, :]
    fv, fw = flux(vl, wl, vr, wr, Tg, cg)
    Fv, Fw = fv @ wt, fw @ wt  # time averages over the step
    lam = dt / per_row(ds, v.ndim)
    if S_bar is not None:
        v += dt * S_bar
    if periodic:
        v -= lam * (Fv - np.roll(Fv, 1, axis=-1))
        w -= lam * (Fw - np.roll(Fw, 1, axis=-1))
        return
    b = vb(taus)  # (g,)
    vr0, wr0 = vL_face[..., 0, :], wL_face[..., 0, :]  # interior trace at s = 0
    vl1, wl1 = vR_face[..., -1, :], wR_face[..., -1, :]  # interior trace at s = 1
    Fv0 = end_flux_left(vr0, wr0, b, Tge, cge) @ wt
    Fv1 = end_flux_right(vl1, wl1, b, Tge, cge) @ wt
    Fwb = np.broadcast_to(np.reshape(-(b @ wt), np.shape(b)[:-1] + (1,)), Fv0.shape + (1,))  # b: (g,) or (rows, g)
    Fv_all = np.concatenate([Fv0[..., None], Fv, Fv1[..., None]], axis=-1)
    Fw_all = np.concatenate([Fwb, Fw, Fwb], axis=-1)
    v -= lam * np.diff(Fv_all, axis=-1)
    w -= lam * np.diff(Fw_all, axis=-1)
