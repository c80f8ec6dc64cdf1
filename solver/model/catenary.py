"""The elastic catenary of a span: the full-physics statics the reduced model approximates.

A cable of axial stiffness EA and weight w per unstretched length, hanging between level supports S
apart with mid-span sag D. With the unstretched arc length p measured from mid-span (Irvine, *Cable
Structures*, eqs 2.5-2.7 for level supports) the shape is

    x(p) = H p / EA + (H / w) asinh(w p / H),
    z(p) = w p^2 / (2 EA) + (H / w) sqrt(1 + (w p / H)^2),

so with the unstretched length L0: S = H L0 / EA + (2 H / w) asinh(w L0 / (2 H)) and
D = w L0^2 / (8 EA) + (H / w) (sqrt(1 + (w L0 / (2 H))^2) - 1). Given S, D, EA and w these two equations
fix the horizontal tension H and L0. The reduced model (MODEL.md section 1) is first order in eps = D/L:
its static tension mu T_ref differs from H by +0.3 % on the thesis line, +6 % at a 40 m sag on 320 m,
and by -21 % where the strain is 45 % (EA / 1000). `statics_error` is that difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Catenary:
    """H_N: horizontal tension [N]; unstretched_m: L0 [m]; support_tension_N: the cable's tension at the
    supports, sqrt(H^2 + (w L0 / 2)^2) [N]; strain_max: its strain there, support tension / EA."""

    H_N: float
    unstretched_m: float
    support_tension_N: float
    strain_max: float


def _length_for(H: float, S: float, EA: float, w: float) -> float:
    """L0 with span(L0) = S at horizontal tension H. span(L) is increasing and concave in L, so Newton's
    method from L = 0 climbs to the root from below without overshooting."""
    L = 0.0
    for _ in range(200):
        u = w * L / (2.0 * H)
        f = H * L / EA + (2.0 * H / w) * math.asinh(u) - S
        step = f / (H / EA + 1.0 / math.sqrt(1.0 + u * u))
        L -= step
        if abs(step) <= 1e-15 * S:
            break
    return L


def _sag_and_slope(H: float, S: float, EA: float, w: float) -> tuple[float, float, float]:
    """(sag, d sag / dH along span = S, L0) at horizontal tension H (implicit differentiation of the span
    equation for dL0/dH)."""
    L = _length_for(H, S, EA, w)
    u = w * L / (2.0 * H)
    r = math.sqrt(1.0 + u * u)
    sag = w * L * L / (8.0 * EA) + (H / w) * (r - 1.0)
    f_L = H / EA + 1.0 / r
    f_H = L / EA + (2.0 / w) * (math.asinh(u) - u / r)
    dsag = (1.0 / r - 1.0) / w - (w * L / (4.0 * EA) + 0.5 * u / r) * f_H / f_L
    return sag, dsag, L


def elastic_catenary(span_m: float, sag_m: float, EA_N: float, weight_N_per_m: float) -> Catenary:
    """The elastic catenary with this span and mid-span sag (level supports). The sag falls as H grows:
    Newton's method on H from the parabola's H, kept inside a bracket that halves where a step leaves it
    (numpy-free plain floats: a run's summary needs it, and importing scipy for it costs ~0.2 s)."""
    S, D, EA, w = float(span_m), float(sag_m), float(EA_N), float(weight_N_per_m)
    H = w * S * S / (8.0 * D)
    lo, hi = 0.0, math.inf  # sag(lo) > D > sag(hi)
    for _ in range(200):
        sag, dsag, L0 = _sag_and_slope(H, S, EA, w)
        g = sag - D
        if g > 0.0:
            lo = H
        else:
            hi = H
        new = H - g / dsag if dsag < 0.0 else math.nan
        if not lo < new < hi:  # outside the bracket: halve it (double while there is no upper end)
            new = 2.0 * H if hi == math.inf else 0.5 * (lo + hi)
        if abs(new - H) <= 1e-15 * H:
            break
        H = new
    T_support = math.hypot(H, 0.5 * w * L0)
    return Catenary(H, L0, T_support, T_support / EA)


def statics_error(reduced_tension_N: float, catenary: Catenary) -> float:
    """(reduced model's static tension) / (elastic catenary's H) - 1."""
    return reduced_tension_N / catenary.H_N - 1.0


def catenary_fields(span_m: float, sag_m: float, EA_N: float, weight_N_per_m: float, reduced_tension_N: float) -> dict:
    """RunInfo's catenary_tension_N, catenary_strain and statics_error for a line of this ruling span."""
    cat = elastic_catenary(span_m, sag_m, EA_N, weight_N_per_m)
    return {
        "catenary_tension_N": cat.H_N,
        "catenary_strain": cat.strain_max,
        "statics_error": statics_error(reduced_tension_N, cat),
    }
