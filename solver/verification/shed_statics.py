"""Independent reference for the static state of a tension section after ice shedding (issue 20, part 5).

Full statics, none of the reduced model's equations: every span is an elastic catenary between the lower
ends of its suspension strings (Irvine, *Cable Structures*, section 2.3: supports at any heights), every
string is a rigid link of length a hanging from a fixed pivot, and its lower end is in equilibrium under the
pulls of its two spans and the string's own tension. The section is strung as a line engineer strings it:
with the ORIGINAL masses per length the strings hang plumb and every span has the same horizontal tension H0
(the catenary's at the ruling span's sag, `strung_lengths`); the cable's unstretched lengths between the
string clamps are then fixed. Shedding changes the weights per length only (ice adds no stiffness), and the
new static state is found by root finding (`scipy.optimize.root`) on

    span n (unstretched length L0, weight w per unstretched length, horizontal tension H, vertical
    reaction V at its left end, p the unstretched arc length from the left end, z up):
        x(p) = H p / EA + (H / w) [asinh(V / H) - asinh((V - w p) / H)]
        z(p) = -V p / EA + w p^2 / (2 EA) + (H / w) [sqrt(1 + ((V - w p) / H)^2) - sqrt(1 + (V / H)^2)]
        x(L0) = the horizontal distance of its ends, z(L0) = their height difference;
    string k (pivot at (x_k, a) above the level of the dead-end clamps, lower end at
    (x_k + a sin phi_k, a (1 - cos phi_k))), the string taking only a force along itself:
        H_{k+1} - H_k = (W_k - V_k + V_{k+1}) tan phi_k    (W_k = w_k L0_k, the weight of span k).

Unknowns H_n, V_n (2 N) and phi_k (N - 1); as many equations. Returns the horizontal tension of every span
[N], every string's swing [deg] (positive: its lower end moved towards the next span, +x) and every span's
mid-span sag [m] (below the chord, at the horizontal middle of the span).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, root

from solver.errors import InputError
from solver.model.catenary import elastic_catenary
from solver.model.statics import ruling_span


@dataclass(frozen=True)
class ShedStatics:
    """tension_N (N,): each span's horizontal tension; swing_deg (N - 1,): each string's swing; sag_m (N,):
    each span's mid-span sag below its chord; unstretched_m (N,): the cable's lengths; attach_x_m,
    attach_z_m (N + 1,): where the cable is held (the dead-end clamps and the strings' lower ends)."""

    tension_N: np.ndarray
    swing_deg: np.ndarray
    sag_m: np.ndarray
    unstretched_m: np.ndarray
    attach_x_m: np.ndarray
    attach_z_m: np.ndarray


def span_shape(p: np.ndarray | float, H: float, V: float, w: float, EA: float):
    """(x, z) of the elastic catenary at unstretched arc length p from its left end (see the module)."""
    r0 = math.sqrt(1.0 + (V / H) ** 2)
    u = (V - w * np.asarray(p)) / H
    x = H * p / EA + (H / w) * (math.asinh(V / H) - np.arcsinh(u))
    z = -V * p / EA + w * np.asarray(p) ** 2 / (2.0 * EA) + (H / w) * (np.sqrt(1.0 + u * u) - r0)
    return x, z


def strung_lengths(spans_m, EA_N: float, weights_N_per_m, H0_N: float) -> np.ndarray:
    """Unstretched lengths of the spans of a section strung at horizontal tension H0 with these weights:
    strings plumb, every span level (V = W / 2) with horizontal length S_n."""
    out = []
    for S, w in zip(np.asarray(spans_m, float), np.asarray(weights_N_per_m, float), strict=True):

        def excess(L: float, S: float = S, w: float = w) -> float:
            return span_shape(L, H0_N, 0.5 * w * L, w, EA_N)[0] - S

        out.append(brentq(excess, 0.5 * S, 2.0 * S, xtol=1e-13))
    return np.asarray(out)


def shed_statics(spans_m, string_length_m: float, EA_N: float, weights_N_per_m, unstretched_m) -> ShedStatics:
    """The static state of a section with these weights per unstretched length and cable lengths."""
    S = np.asarray(spans_m, float)
    w = np.asarray(weights_N_per_m, float)
    L0 = np.asarray(unstretched_m, float)
    N, a, EA = S.size, float(string_length_m), float(EA_N)
    if not (w.size == L0.size == N) or np.any(w <= 0.0):
        raise InputError("shed_statics needs one positive weight and one unstretched length per span")
    W = w * L0
    pivots = np.concatenate([[0.0], np.cumsum(S)])
    H_scale = float(np.mean(w * S * S / (8.0 * 0.03 * S)))  # the order of the tension (sag 3 % of the span)

    def ends(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, z = pivots.copy(), np.zeros(N + 1)
        x[1:N] += a * np.sin(phi)
        z[1:N] = a * (1.0 - np.cos(phi))
        return x, z

    def unpack(u: np.ndarray):
        return u[:N] * H_scale, u[N : 2 * N] * 0.5 * W, u[2 * N :]

    def residual(u: np.ndarray) -> np.ndarray:
        H, V, phi = unpack(u)
        if np.any(H <= 0.0):
            return np.full(u.size, 1e3)
        x, z = ends(phi)
        res = np.empty(u.size)
        for n in range(N):
            xe, ze = span_shape(L0[n], H[n], V[n], w[n], EA)
            res[n] = (xe - (x[n + 1] - x[n])) / S[n]
            res[N + n] = (ze - (z[n + 1] - z[n])) / S[n]
        res[2 * N :] = (H[1:] - H[:-1] - (W[:-1] - V[:-1] + V[1:]) * np.tan(phi)) / H_scale
        return res

    guess = np.concatenate([np.ones(N), np.ones(N), np.zeros(N - 1)])
    for H_try in (1.0, 0.5, 2.0, 0.25, 4.0):  # the tension's scale is only a guess: try a few starts
        guess[:N] = H_try
        sol = root(residual, guess, method="hybr", options={"xtol": 1e-14})
        if sol.success and np.max(np.abs(residual(sol.x))) < 1e-10:
            break
    else:
        raise InputError(f"shed_statics: no static state found ({sol.message})")
    H, V, phi = unpack(sol.x)
    if np.any(np.abs(phi) >= 0.5 * math.pi):
        raise InputError("shed_statics: a string swung beyond the horizontal")
    x, z = ends(phi)
    sag = np.empty(N)
    for n in range(N):
        shape = (H[n], V[n], w[n], EA)
        half = 0.5 * (x[n + 1] - x[n])
        p_mid = brentq(lambda p, shape=shape, half=half: span_shape(p, *shape)[0] - half, 0.0, L0[n], xtol=1e-13)
        sag[n] = 0.5 * (z[n + 1] - z[n]) - float(span_shape(p_mid, *shape)[1])
    return ShedStatics(H, np.degrees(phi), sag, L0, x, z)


def section_after_shedding(
    spans_m, sag_m: float, string_length_m: float, EA_N: float, g: float, strung_mass_kg_per_m, mass_kg_per_m
) -> ShedStatics:
    """A section strung with the masses `strung_mass_kg_per_m` (per span) at the ruling span's sag `sag_m`
    (H0 = the elastic catenary's horizontal tension there, with the ruling span's strung mass if all are
    equal, else their length-weighted mean), then loaded with `mass_kg_per_m` (per span)."""
    S = np.asarray(spans_m, float)
    m0 = np.broadcast_to(np.asarray(strung_mass_kg_per_m, float), S.shape)
    m1 = np.broadcast_to(np.asarray(mass_kg_per_m, float), S.shape)
    m_ref = float(np.sum(m0 * S) / np.sum(S))
    H0 = elastic_catenary(ruling_span(S), sag_m, EA_N, m_ref * g).H_N
    L0 = strung_lengths(S, EA_N, m0 * g, H0)
    return shed_statics(S, string_length_m, EA_N, m1 * g, L0)
