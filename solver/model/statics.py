"""Line parameters and the stationary solution (thesis eqs 3.1-3.7, Algorithm 1 step 1).

Everything here is dimensional (SI) on the way in; the scaled quantities of the thesis
(eps, mu, S0, T_ref, omega_ref) are computed once and named as such.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from solver.errors import InputError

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


def ruling_span(spans: tuple[float, ...] | np.ndarray) -> float:
    """The ruling span sqrt(sum S^3 / sum S) of a tension section (docs/sections.md): the one span
    whose tension-sag behaviour stands for the section's. Exactly S for equal spans."""
    S = np.asarray(spans, dtype=float)
    if np.all(S == S[0]):
        return float(S[0])
    return float(math.sqrt(np.sum(S**3) / np.sum(S)))


@dataclass(frozen=True)
class LineParams:
    """One tension section of a line in dimensional (SI) units: `n_spans` spans between two strain
    (dead-end) towers, with one horizontal tension.

    m: mass per length [kg/m]; g: gravity [m/s^2]; EA: axial stiffness [N]; span: tower spacing S [m]
    (with `spans_m`: the ruling span); sag: static mid-span sag D [m] of that span; n_spans: N >= 1;
    string_length: suspension-string length a [m] (the inner towers hold the cable through a string;
    unused when N = 1); spans_m: the spans' lengths when they differ (empty: N spans of `span`).
    """

    m: float = 1.0
    g: float = 9.8
    EA: float = 2.156e7
    span: float = 320.0
    sag: float = 9.0
    n_spans: int = 2
    string_length: float = 3.0
    spans_m: tuple[float, ...] = ()

    @property
    def span_lengths_m(self) -> np.ndarray:
        """Every span's length [m], shape (N,)."""
        return np.asarray(self.spans_m, dtype=float) if self.spans_m else np.full(self.n_spans, self.span)

    def __post_init__(self) -> None:
        if self.spans_m:
            spans = tuple(_check_positive("spans_m entries", x, "m") for x in self.spans_m)
            object.__setattr__(self, "spans_m", spans)
            object.__setattr__(self, "n_spans", len(spans))
            object.__setattr__(self, "span", ruling_span(spans))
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
    With spans of different lengths (docs/sections.md) the scales are the reference (ruling) span's:
    lengths = L_n / L per span, sigma = the per-span offsets of the string coupling
    X*(end; n) = X*(0; n + 1) + sigma_n, S0 = sum(sigma) / sum(lengths); equal spans: lengths 1, sigma S0.
    """

    params: LineParams
    L: float
    eps: float
    mu: float
    S0: float
    T_ref: float
    omega_ref: float
    lengths: np.ndarray | None = None
    sigma: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = self.params.n_spans
        if self.lengths is None:
            object.__setattr__(self, "lengths", np.ones(n))
        if self.sigma is None:
            object.__setattr__(self, "sigma", np.full(n, self.S0))

    @property
    def Lambda(self) -> float:
        """Sum of the spans' lengths in reference units (N for equal spans)."""
        return float(np.sum(self.lengths))

    @property
    def equal_spans(self) -> bool:
        return bool(np.all(self.lengths == 1.0))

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
    if not p.spans_m or np.all(p.span_lengths_m == p.span):
        return Statics(p, L, eps, mu, S0, T_ref, omega_ref)
    lam = section_lengths(p.span_lengths_m / L, eps, mu)
    sigma = lam * mu - (8.0 / 3.0) * lam**3
    return Statics(p, L, eps, mu, float(np.sum(sigma) / np.sum(lam)), T_ref, omega_ref, lam, sigma)


def section_lengths(spans_over_L: np.ndarray, eps: float, mu: float) -> np.ndarray:
    """Unstretched span lengths lambda_n = L_n / L of a section strung so that every suspension string
    hangs plumb in the static state at T0* = mu (docs/sections.md): the roots near S_n / S of
    lambda (1 + eps^2 mu) - (8/3) eps^2 lambda^3 = S_n / L (lambda = 1 for the reference span itself)."""
    e2 = eps * eps
    lam = spans_over_L / (1.0 + e2 * (mu - 8.0 / 3.0))
    for _ in range(30):
        f = lam * (1.0 + e2 * mu) - (8.0 / 3.0) * e2 * lam**3 - spans_over_L
        step = f / (1.0 + e2 * mu - 8.0 * e2 * lam**2)
        lam = lam - step
        if np.all(np.abs(step) <= 1e-15 * lam):
            break
    if not np.all(1.0 + e2 * mu - 8.0 * e2 * lam**2 > 0.0):
        raise InputError("a span is too long against the section's ruling span for the shallow-cable model")
    return lam


def sag_for_tension(p: LineParams, tension_N: float) -> float:
    """The static sag D [m] of the (ruling) span of p at which the static horizontal tension
    mu T_ref = m g L^2 / (8 D) equals tension_N (the other way of giving a section's stringing)."""
    from scipy.optimize import brentq

    def excess(D: float) -> float:
        return solve_statics(replace(p, sag=D)).static_tension_N - tension_N

    top = 0.999 * MAX_SAG_RATIO * p.span
    guess = p.m * p.g * p.span**2 / (8.0 * tension_N)  # the parabola's sag; the model's is within O(eps^2)

    def safe(D: float) -> float:
        try:
            return excess(D)
        except InputError:  # outside the statics' own range
            return math.nan

    lo = next((D for D in (0.5 * guess, 0.8 * guess, 0.95 * guess) if safe(D) > 0.0), 0.5 * guess)
    hi = next((D for D in (2.0 * guess, 1.5 * guess, 1.2 * guess, 1.05 * guess) if D < top and safe(D) < 0.0), top)
    if not (lo < hi and safe(lo) > 0.0 > safe(hi)):
        low = safe(top) + tension_N
        limit = f"; at the largest sag it allows ({top:.4g} m) the tension is {low:.6g} N" if low == low else ""
        raise InputError(
            f"tension_N {tension_N:g} N is outside what a {p.span:g} m span of this conductor can hang at in the "
            f"shallow-cable model (sag below {MAX_SAG_RATIO:g} x span{limit})"
        )
    return float(brentq(excess, lo, hi, xtol=1e-12, rtol=1e-14))


def static_Y(s: np.ndarray) -> np.ndarray:
    """Static vertical shape Y0*(s) = 4 s (s - 1) (eq 3.7)."""
    return 4.0 * s * (s - 1.0)


def static_w(s: np.ndarray) -> np.ndarray:
    """Static slope w0 = dY0*/ds = 8 s - 4."""
    return 8.0 * s - 4.0
