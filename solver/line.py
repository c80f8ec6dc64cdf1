"""Line parameters and the stationary solution (thesis eqs 3.1-3.7, Algorithm 1 step 1).

Everything here is dimensional (SI) on the way in; the scaled quantities of the thesis
(eps, mu, S0, T_ref, omega_ref) are computed once and named as such.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

#: Largest sag-to-span ratio accepted: the model is a shallow-cable (eps << 1) asymptotic one.
MAX_SAG_RATIO = 0.25


def _check_positive(name: str, value: float, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise InputError(f"{name} must be a finite number > 0 {unit}, got {value!r}")
    return x


@dataclass(frozen=True)
class LineParams:
    """A line of `n_spans` equal spans in dimensional (SI) units.

    m: mass per length [kg/m]; g: gravity [m/s^2]; EA: axial stiffness [N]; span: tower spacing S [m];
    sag: static mid-span sag D [m]; n_spans: N >= 1; string_length: suspension-string length a [m]
    (the inner towers hold the cable through a string; unused when N = 1).
    """

    m: float = 1.0
    g: float = 9.8
    EA: float = 2.156e7
    span: float = 320.0
    sag: float = 9.0
    n_spans: int = 2
    string_length: float = 3.0

    def __post_init__(self) -> None:
        for name, unit in (("m", "kg/m"), ("g", "m/s^2"), ("EA", "N"), ("span", "m"), ("sag", "m")):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name), unit))
        n = self.n_spans
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"n_spans must be an integer >= 1, got {n!r}")
        object.__setattr__(self, "n_spans", int(n))
        a = _check_positive("string_length", self.string_length, "m")
        object.__setattr__(self, "string_length", a)
        ratio = self.sag / self.span
        if ratio >= MAX_SAG_RATIO:
            raise InputError(
                f"sag must be below {MAX_SAG_RATIO} x span ({MAX_SAG_RATIO * self.span:g} m) for the "
                f"shallow-cable model, got {self.sag:g} m on a {self.span:g} m span"
            )


@dataclass(frozen=True)
class Statics:
    """Scales and the stationary state of a line (MODEL.md section 1).

    L: unstretched length per span [m]; eps = D/L; mu = alpha L^4 / D^2 (the static scaled tension T0*);
    S0 = mu - 8/3; T_ref = eps^2 EA [N]; omega_ref = eps sqrt(EA/m) / L [1/s], so t = t_star / omega_ref.
    """

    params: LineParams
    L: float
    eps: float
    mu: float
    S0: float
    T_ref: float
    omega_ref: float

    @property
    def static_tension_N(self) -> float:
        return self.mu * self.T_ref

    @property
    def y_scale_m(self) -> float:
        """Metres per unit of Y* (vertical): eps L."""
        return self.eps * self.L

    @property
    def x_scale_m(self) -> float:
        """Metres per unit of X* (along the line): eps^2 L."""
        return self.eps**2 * self.L

    @property
    def energy_scale_J(self) -> float:
        """Joules per unit of the scaled energy E* (MODEL.md section 3): eps^4 EA L."""
        return self.eps**4 * self.params.EA * self.L

    def seconds(self, t_star: float) -> float:
        return t_star / self.omega_ref

    def t_star(self, seconds: float) -> float:
        return seconds * self.omega_ref


def unstretched_length(p: LineParams) -> float:
    """Positive root of the quartic alpha L^4 + L^2 - S L - (8/3) D^2 = 0, alpha = m g / (8 EA D).

    The quartic is convex for L > 0 and negative at L = 0, so it has exactly one positive root;
    it is taken from numpy.roots and polished by Newton's method to round-off.
    """
    alpha = p.m * p.g / (8.0 * p.EA * p.sag)
    S, D = p.span, p.sag
    roots = np.roots([alpha, 0.0, 1.0, -S, -(8.0 / 3.0) * D * D])
    real = [r.real for r in roots if abs(r.imag) <= 1e-9 * abs(r) and r.real > 0]
    if len(real) != 1:
        raise InputError(f"sag {D:g} m on span {S:g} m admits no physical unstretched length")
    L = real[0]
    for _ in range(3):  # Newton polish to round-off
        f = alpha * L**4 + L**2 - S * L - (8.0 / 3.0) * D * D
        L -= f / (4 * alpha * L**3 + 2 * L - S)
    if not (0.5 * S < L < 2.0 * S):
        raise InputError(
            f"sag {D:g} m with EA {p.EA:g} N and m g {p.m * p.g:g} N/m gives an unstretched length "
            f"{L:g} m outside (S/2, 2S): the cable stretch is outside the model's range"
        )
    return float(L)


def solve_statics(p: LineParams) -> Statics:
    """Scales and static state of the thesis's reduced model (eqs 3.1-3.7)."""
    L = unstretched_length(p)
    alpha = p.m * p.g / (8.0 * p.EA * p.sag)
    eps = p.sag / L
    mu = alpha * L**4 / p.sag**2
    S0 = mu - 8.0 / 3.0
    T_ref = eps**2 * p.EA
    omega_ref = eps * math.sqrt(p.EA / p.m) / L
    return Statics(p, L, eps, mu, S0, T_ref, omega_ref)


def static_Y(s: np.ndarray) -> np.ndarray:
    """Static vertical shape Y0*(s) = 4 s (s - 1) (eq 3.7)."""
    return 4.0 * s * (s - 1.0)


def static_w(s: np.ndarray) -> np.ndarray:
    """Static slope w0 = dY0*/ds = 8 s - 4."""
    return 8.0 * s - 4.0
