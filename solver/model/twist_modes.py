"""The twist of one span in modes, advanced exactly (issue 21; docs/torsion.md sections 3 and 5), in SI.

On a span of length L with theta = 0 at both clamps the twist is theta(x, t) = sum_k a_k(t) sin(k pi x / L),
k = 1..K. Galerkin in these sines gives, with the pendulums' point inertia J_p = m_p l^2 and stiffness
k_p = m_p g l at x_p (docs/torsion.md section 5),

    M a_tt + gamma M a_t + K a = F(t),   F_k = integral_0^L q(x, t) sin(k pi x / L) dx,
    M_jk = (I L / 2) delta_jk + sum_p J_p phi_j(x_p) phi_k(x_p),
    K_jk = (GJ (k pi / L)^2 + k_g)(L / 2) delta_jk + sum_p k_p phi_j(x_p) phi_k(x_p),

q the moment per length that drives the twist (aerodynamic, less the static one, and the ice's inertial coupling
-S_y y_tt - S_z z_tt). The damping gamma M (c_th = gamma I per length: mass-proportional) stays diagonal in the
modes of K v = omega^2 M v (V^T M V = 1, `SpanModes.modes`); each obeys eta'' + gamma eta' + omega^2 eta = g(t),
g = V^T F, and `step_exact` advances it exactly for a source linear in time: no CFL, no dispersion, any omega h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def step_exact(
    eta: np.ndarray, eta_t: np.ndarray, omega2: np.ndarray, gamma: float, g0: np.ndarray, g1: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact solution of eta'' + gamma eta' + omega2 eta = g0 + g1 t over [0, h] from (eta, eta_t) (docs/torsion.md
    section 3), for any damping (under-, critically and over-damped alike), elementwise over the modes.

    Particular solution a_p(t) = (g0 + g1 t) / omega2 - gamma g1 / omega2^2; the rest u = eta - a_p obeys the free
    equation: u(h) = e^(-beta h) [(C + beta Sn) u0 + Sn u0'], u'(h) = e^(-beta h) [-omega2 Sn u0 + (C - beta Sn) u0'],
    beta = gamma / 2, nu^2 = omega2 - beta^2, C = cos(nu h), Sn = sin(nu h) / nu (cosh, sinh for nu^2 < 0; 1, h at
    nu = 0)."""
    omega2 = np.asarray(omega2, dtype=float)
    beta = 0.5 * gamma
    C, Sn = _cos_sinc(omega2 - beta * beta, h)
    decay = math.exp(-beta * h)
    ap0 = g0 / omega2 - gamma * g1 / (omega2 * omega2)
    u0, u0t = eta - ap0, eta_t - g1 / omega2
    u = decay * ((C + beta * Sn) * u0 + Sn * u0t)
    ut = decay * (-omega2 * Sn * u0 + (C - beta * Sn) * u0t)
    return ap0 + g1 * h / omega2 + u, g1 / omega2 + ut


def _cos_sinc(nu2: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(cos(nu h), sin(nu h) / nu) for nu^2 >= 0, (cosh, sinh / |nu|) for nu^2 < 0, elementwise."""
    nu = np.sqrt(np.abs(nu2))
    x = nu * h
    small = x < 1e-4
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        osc = np.where(nu2 >= 0.0, np.cos(x), np.cosh(x))
        sinc = np.where(nu2 >= 0.0, np.sin(x), np.sinh(x)) / np.where(small, 1.0, nu)
    series = h * (1.0 - np.sign(nu2) * x * x / 6.0)  # sin(x)/nu or sinh(x)/nu near nu = 0
    return osc, np.where(small, series, sinc)


@dataclass(frozen=True)
class Pendulum:
    """A detuning pendulum on a span: at x_m from its first clamp, inertia J = m l^2 [kg m^2], stiffness m g l [N m]."""

    x_m: float
    inertia: float
    stiffness: float


@dataclass
class SpanModes:
    """The sine basis of one span's twist and its mass and stiffness matrices (module docstring)."""

    length_m: float
    K: int
    I: float  # polar mass moment per length [kg m]
    pendulums: tuple[Pendulum, ...] = ()
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        k = np.arange(1, self.K + 1)
        self.wavenumber2 = (k * math.pi / self.length_m) ** 2
        half = 0.5 * self.length_m
        self.M = self.I * half * np.eye(self.K)
        self.K_point = np.zeros((self.K, self.K))
        for p in self.pendulums:
            phi = self.shape(np.array([p.x_m]))[:, 0]
            self.M += p.inertia * np.outer(phi, phi)
            self.K_point += p.stiffness * np.outer(phi, phi)

    def shape(self, x_m: np.ndarray) -> np.ndarray:
        """phi_k(x) = sin(k pi x / L), shape (K, len(x))."""
        k = np.arange(1, self.K + 1)[:, None]
        return np.sin(k * math.pi * np.asarray(x_m, dtype=float)[None, :] / self.length_m)

    def stiffness(self, GJ: float, k_g: float) -> np.ndarray:
        """K (K x K) at torsional stiffness GJ [N m^2] and gravity stiffness k_g [N m/m per rad]."""
        return np.diag((GJ * self.wavenumber2 + k_g) * 0.5 * self.length_m) + self.K_point

    def modes(self, GJ: float, k_g: float) -> tuple[np.ndarray, np.ndarray]:
        """(omega^2 (K,), V (K x K)) of K v = omega^2 M v with V^T M V = 1 (cached per GJ, k_g)."""
        key = (GJ, k_g)
        got = self._cache.get(key)
        if got is None:
            if not self.pendulums:  # diagonal: the sines are the modes
                w2 = (GJ * self.wavenumber2 + k_g) / self.I
                got = (w2, np.diag(1.0 / np.sqrt(np.diag(self.M))))
            else:
                from scipy.linalg import eigh

                got = eigh(self.stiffness(GJ, k_g), self.M)
            if len(self._cache) > 4:
                self._cache.clear()
            self._cache[key] = got
        return got

    def frequencies_hz(self, GJ: float, k_g: float) -> np.ndarray:
        """The span's torsional natural frequencies [Hz] (K of them, ascending)."""
        w2 = self.modes(GJ, k_g)[0]
        return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * math.pi)


def pendulum_frequency_exact(GJ: float, I: float, L: float, a: float, J: float, k: float, f_guess: float) -> float:
    """The first torsional frequency [Hz] of a span with one pendulum at x = a (docs/torsion.md section 5): the root
    of GJ kappa (cot(kappa a) + cot(kappa b)) + k - omega^2 J = 0, kappa = omega sqrt(I / GJ), b = L - a, below
    the bare span's second mode, bracketed from f_guess."""
    from scipy.optimize import brentq

    b = L - a

    def f(freq: float) -> float:
        w = 2.0 * math.pi * freq
        kap = w * math.sqrt(I / GJ)
        return GJ * kap * (1.0 / math.tan(kap * a) + 1.0 / math.tan(kap * b)) + k - w * w * J

    lo = 1e-6 * f_guess
    hi = 0.999 * math.pi / (max(a, b) * math.sqrt(I / GJ)) / (2.0 * math.pi)  # cot's first pole
    return float(brentq(f, lo, hi, xtol=1e-14))
