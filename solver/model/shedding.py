"""A tension section whose spans carry different masses per length (ice shedding, docs/ice_shedding.md).

Span n carries m_n = rho_n m, m the line's reference mass (the scenario's); the scales stay those of m.
Per span: rho_n Y*_tt = T* Y*_ss - 8 mu rho_n (+ the force per length f), wave speed c_n = sqrt(T*/rho_n);
the tension law is unchanged. This module holds the static state of such a section in closed form, with the
stringing sigma_n fixed by the line as strung with the reference mass (strings plumb at T0* = mu), and the
account of the instant the ice falls off. Nothing here knows about a numerical scheme.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from solver.errors import InputError
from solver.model.statics import Statics


def static_tension_star(S0: float, load2: np.ndarray, lengths: np.ndarray) -> float:
    """The static tension T0* of a section whose span n (length lambda_n) carries the scaled static load
    per length Q_n (|Q_n|^2 = load2[n]; in still air Q_n = mu rho_n): the positive root of

        T^2 (T - S0) = (8/3) sum_n Q_n^2 lambda_n^3 / Lambda,    Lambda = sum_n lambda_n

    (the tension law for the spans' parabolas Y0* = (4 Q_n / T) x* (x* - lambda_n)). The left side increases
    for T > max(0, 2 S0 / 3), so the root above max(0, S0) is the only one: Cardano's trigonometric or
    hyperbolic form, polished by two Newton steps."""
    lam = np.asarray(lengths, float)
    r = (8.0 / 3.0) * float(np.sum(np.asarray(load2, float) * lam**3) / np.sum(lam))
    if r <= 0.0:
        raise InputError("static_tension_star: the spans carry no load")
    # T = y + S0 / 3 turns T^3 - S0 T^2 - r = 0 into the depressed cubic y^3 + p y + q = 0
    p, q = -S0 * S0 / 3.0, -2.0 * S0**3 / 27.0 - r
    disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
    if disc >= 0.0:
        sq = math.sqrt(disc)
        y = math.copysign(abs(-q / 2.0 + sq) ** (1.0 / 3.0), -q / 2.0 + sq)
        y += math.copysign(abs(-q / 2.0 - sq) ** (1.0 / 3.0), -q / 2.0 - sq)
    else:  # three real roots (S0 < 0 and a load below -4 S0^3 / 27; two are negative): the largest
        rad = 2.0 * math.sqrt(-p / 3.0)
        y = rad * math.cos(math.acos(3.0 * q / (p * rad)) / 3.0)
    T = y + S0 / 3.0
    for _ in range(2):
        T -= (T * T * (T - S0) - r) / (T * (3.0 * T - 2.0 * S0))
    return float(T)


@dataclass(frozen=True)
class ShedState:
    """Static state of a section with masses rho_n m (still air). Scaled: T_star (N,) each span's tension
    (all equal to T_uniform without string stiffness), X_star (N + 1,) X* at the span ends (0 at the dead
    ends); in SI: tension_N (N,), sag_m (N,) mid-span sags, delta_m (N - 1,) the strings' lower ends from
    their pivots' verticals (+: towards the next span), swing_deg (N - 1,)."""

    T_uniform: float
    T_star: np.ndarray
    X_star: np.ndarray
    tension_N: np.ndarray
    sag_m: np.ndarray
    delta_m: np.ndarray
    swing_deg: np.ndarray


def _march(T1: float, st: Statics, rho: np.ndarray, kappa: float) -> tuple[np.ndarray, np.ndarray]:
    """Span tensions and X* at the span ends from the first span's tension T1: per span
    X*(0; n + 1) = X*(0; n) + T_n lambda_n - (8/3) mu^2 rho_n^2 lambda_n^3 / T_n^2 - sigma_n, and at string k
    T_{k+1} = T_k + kappa P_k X*(0; k + 1), P_k = 4 mu (rho_k lambda_k + rho_{k+1} lambda_{k+1})."""
    lam, sig, mu = st.lengths, st.sigma, st.mu
    N = lam.size
    T, X = np.empty(N), np.zeros(N + 1)
    T[0] = T1
    for n in range(N):
        X[n + 1] = X[n] + T[n] * lam[n] - (8.0 / 3.0) * mu**2 * rho[n] ** 2 * lam[n] ** 3 / T[n] ** 2 - sig[n]
        if n + 1 < N:
            T[n + 1] = T[n] + kappa * 4.0 * mu * (rho[n] * lam[n] + rho[n + 1] * lam[n + 1]) * X[n + 1]
            if T[n + 1] <= 0.0:
                T[n + 1] = 1e-300  # the march left the physical range: the residual below says so
    return T, X


def shed_static_state(st: Statics, rho, string_stiffness: bool = False) -> ShedState:
    """The static state of the section of `st` (strung with the reference mass) when span n carries rho_n m.

    Leading order (the reduced model as it runs, strings free to swing): the tension T0* of
    `static_tension_star` with Q_n = mu rho_n, uniform over the section. With `string_stiffness` the first
    correction for the strings' pendulum stiffness (docs/ice_shedding.md, section 6): a string swung by
    delta carries the horizontal force V delta / a, so the span tensions step by kappa P_k X*_k at string k,
    kappa = eps^3 L / a; found by a scalar root (the first span's tension) of X*(end; N) = 0."""
    rho = np.asarray(rho, float)
    lam, mu, N = st.lengths, st.mu, st.params.n_spans
    if rho.shape != (N,) or np.any(rho <= 0.0):
        raise InputError(f"shed_static_state needs {N} positive mass ratios, got {rho!r}")
    T0 = static_tension_star(st.S0, (mu * rho) ** 2, lam)
    kappa = st.eps**3 * st.L / st.params.string_length if string_stiffness else 0.0
    T1 = T0
    if kappa > 0.0 and N > 1:
        lo, hi = 0.5 * T0, 2.0 * T0
        T1 = brentq(lambda T: _march(T, st, rho, kappa)[1][-1], lo, hi, xtol=1e-15, rtol=1e-14)
    T, X = _march(T1, st, rho, kappa)
    if kappa == 0.0:
        T[:] = T0
    delta = st.x_scale_m * X[1:N]
    a = st.params.string_length
    swing = np.degrees(np.arcsin(np.clip(delta / a, -1.0, 1.0)))
    sag = st.y_scale_m * mu * rho * lam**2 / T
    return ShedState(T0, T, X, T * st.T_ref, sag, delta, swing)


@dataclass(frozen=True)
class Jump:
    """The instant ice falls off (docs/ice_shedding.md, section 7). dv (rows, 1): the shift of v = Y*_t + b t
    that keeps Y*_t continuous when the boundary rate b of a row changes (0 in still air); energy_shed: the
    scaled energy the falling ice takes away, sum_n (rho_n - rho'_n) int ((1/2)|Y*_t|^2 + 8 mu Y*) ds."""

    dv: np.ndarray
    energy_shed: float


def jump(t_star: float, b_old: np.ndarray, b_new: np.ndarray, rho_old, rho_new, kinetic_potential) -> Jump:
    """Account of a shedding at t_star. b_old, b_new: the rows' boundary rates before and after (vertical
    rows 8 mu - f_z0 / rho_n, across rows -f_y0 / rho_n); kinetic_potential (N,): per span
    int ((1/2)(Y*_t^2 + Z*_t^2) + 8 mu Y*) ds at t_star (per unit mass ratio)."""
    d_rho = np.asarray(rho_old, float) - np.asarray(rho_new, float)
    dv = (np.asarray(b_new, float) - np.asarray(b_old, float)) * t_star
    return Jump(dv[:, None], float(np.sum(d_rho * np.asarray(kinetic_potential, float))))


def static_loads(mu: float, rho, fz0: float = 0.0, fy0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The static loads per length (Q_z, Q_y) of spans of mass ratios rho under the constant aerodynamic force
    (f_z0, f_y0) per length (scaled, `Forcing`): Q_z = mu rho - f_z0 / 8, Q_y = -f_y0 / 8 (docs/ice_shedding.md
    section 5; each span hangs in Y0* = (4 Q_z / T0*) x* (x* - lambda), Z0* the same with Q_y, T0* from
    `static_tension_star` with |Q|^2). The force is the span's own (its diameter changes with its ice)."""
    rho = np.asarray(rho, float)
    return mu * rho - fz0 / 8.0, np.full(rho.shape, -fy0 / 8.0)


def row_rates(forcing, rho) -> np.ndarray:
    """The boundary rates b (v = Y*_t + b t*) of a 3-D run's 2 N rows when span n carries rho_n: the static
    acceleration 8 mu - f_z0 / rho_n (vertical rows), -f_y0 / rho_n (across rows). rho = 1 everywhere gives
    `forcing.vb_rate` itself (the same array: the compiled loops key on it). A shedding in wind changes b, and
    v by (b' - b) t_s (`jump`)."""
    rho = np.asarray(rho, float)
    if np.all(rho == 1.0):
        return forcing.vb_rate
    out = np.concatenate([8.0 * forcing.mu - forcing.fz0 / rho, -forcing.fy0 / rho])
    out.flags.writeable = False
    return out
