"""The cable in sine modes: the Galerkin system of N spans with K modes each.

With Y* = P + Z, P(s) = 4 s (s - 1) the static shape (eq 3.7) and Z = sum_k z_k(t) sin(k pi s), the model
Y*_tt = T+ Y*_ss - 8 mu (eq 3.10, Y* = 0 at both ends) is exactly diagonal:

    z_k'' = -T+ (k pi)^2 z_k + 8 (T+ - mu) g_k,    g_k = 4 / (k pi) for odd k, 0 for even k,
    integral_0^1 w^2 = 16/3 - 8 sum_k g_k z_k + sum_k (k pi)^2 z_k^2 / 2,

and the tension law (`solver.model.cable.tension_star`) closes it. Used by the independent reference
(`solver.verification.reference`) and by the modal scheme (`solver.schemes.modal`); the derivation is
in the reference's docstring.
"""

from __future__ import annotations

import math

import numpy as np

from solver.model.cable import tension_star

#: Panels x Gauss points used to project a user profile onto the sines.
PROFILE_PANELS = 4096
PROFILE_GAUSS = 8


def mode_numbers(modes: int) -> np.ndarray:
    """k = 1..modes as floats."""
    return np.arange(1, modes + 1, dtype=float)


def forcing_weights(k: np.ndarray) -> np.ndarray:
    """g_k: sine coefficients of the constant 1 on (0, 1), 4/(k pi) for odd k and 0 for even k."""
    odd = (np.rint(k).astype(int) % 2) == 1
    return np.where(odd, 4.0 / (k * math.pi), 0.0)


def project_sines(func, modes: int, panels: int = PROFILE_PANELS, gauss: int = PROFILE_GAUSS) -> np.ndarray:
    """b_k = 2 integral_0^1 func(s) sin(k pi s) ds by composite Gauss-Legendre quadrature."""
    x, wq = np.polynomial.legendre.leggauss(gauss)
    edges = np.linspace(0.0, 1.0, panels + 1)
    h = np.diff(edges)
    s = (edges[:-1, None] + 0.5 * h[:, None] * (x[None, :] + 1.0)).ravel()
    weights = (0.5 * h[:, None] * wq[None, :]).ravel()
    fs = func(s) * weights
    k = mode_numbers(modes)
    return 2.0 * np.sin(np.pi * np.outer(k, s)) @ fs


class ModalCable:
    """The Galerkin system of N spans with K modes each (the equations in the module docstring)."""

    def __init__(self, n_spans: int, mu: float, modes: int) -> None:
        self.n_spans = n_spans
        self.mu = mu
        self.modes = modes
        self.S0 = mu - 8.0 / 3.0
        self.k_pi = mode_numbers(modes) * math.pi
        self.k_pi2 = self.k_pi * self.k_pi
        self.g = forcing_weights(mode_numbers(modes))

    def w2_per_span(self, z: np.ndarray) -> np.ndarray:
        """integral_0^1 w^2 per span from coefficients z (n_spans, K)."""
        return 16.0 / 3.0 - 8.0 * (z @ self.g) + 0.5 * ((z * z) @ self.k_pi2)

    def tension(self, z: np.ndarray) -> float:
        return tension_star(self.S0, self.w2_per_span(z))

    def acceleration(self, z: np.ndarray, T: float) -> np.ndarray:
        """z'' for the tension T* (slack-safe: T+ only, never 1/c)."""
        Tp = max(T, 0.0)
        return -Tp * self.k_pi2 * z + 8.0 * (Tp - self.mu) * self.g

    def energy(self, z: np.ndarray, zt: np.ndarray) -> float:
        """E (MODEL.md section 3) of the truncated system; conserved exactly by it."""
        Tp = max(self.tension(z), 0.0)
        kinetic = 0.25 * np.sum(zt * zt)
        potential = 8.0 * self.mu * np.sum(-2.0 / 3.0 + 0.5 * (z @ self.g))
        return float(kinetic + potential + 0.5 * self.n_spans * Tp * Tp)

    def nodes(self, z: np.ndarray, zt: np.ndarray, s: np.ndarray, t_star: float) -> tuple[np.ndarray, ...]:
        """(Y*, v, w) at points s per span; v = Y*_t + 8 mu t (eq 3.12), w = Y*_s."""
        kp = self.k_pi
        sin = np.sin(np.outer(kp, s))
        cos = np.cos(np.outer(kp, s))
        Y = 4.0 * s * (s - 1.0) + z @ sin
        v = zt @ sin + 8.0 * self.mu * t_star
        w = (8.0 * s - 4.0) + (z * kp) @ cos
        return Y, v, w
