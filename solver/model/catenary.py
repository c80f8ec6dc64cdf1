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
    """L0 with span(L0) = S at horizontal tension H (span grows with L0)."""
    from scipy.optimize import brentq

    def excess(L: float) -> float:
        return H * L / EA + (2.0 * H / w) * math.asinh(w * L / (2.0 * H)) - S

    hi = S
    while excess(hi) < 0.0:
        hi *= 1.5
    return float(brentq(excess, 1e-9 * S, hi, xtol=1e-13 * S, rtol=1e-15))


def elastic_catenary(span_m: float, sag_m: float, EA_N: float, weight_N_per_m: float) -> Catenary:
    """The elastic catenary with this span and mid-span sag (level supports)."""
    from scipy.optimize import brentq

    S, D, EA, w = float(span_m), float(sag_m), float(EA_N), float(weight_N_per_m)

    def sag_excess(H: float) -> float:  # falls as H grows
        L = _length_for(H, S, EA, w)
        return w * L * L / (8.0 * EA) + (H / w) * (math.sqrt(1.0 + (w * L / (2.0 * H)) ** 2) - 1.0) - D

    parabola = w * S * S / (8.0 * D)
    lo, hi = parabola / 2.0, parabola * 2.0
    while sag_excess(lo) < 0.0:
        lo /= 2.0
    while sag_excess(hi) > 0.0:
        hi *= 2.0
    H = float(brentq(sag_excess, lo, hi, xtol=1e-13 * parabola, rtol=1e-15))
    L0 = _length_for(H, S, EA, w)
    T_support = math.hypot(H, 0.5 * w * L0)
    return Catenary(H, L0, T_support, T_support / EA)


def statics_error(reduced_tension_N: float, catenary: Catenary) -> float:
    """(reduced model's static tension) / (elastic catenary's H) - 1."""
    return reduced_tension_N / catenary.H_N - 1.0
