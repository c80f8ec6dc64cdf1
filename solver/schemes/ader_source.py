"""Sources inside the ADER step: a space-time predictor for v_t = T* w_s + S(v, t), w_t = v_s (issue 6).

The wind and damping accelerations S (`solver.model.forcing`) are pointwise functions of the velocity
Y*_t = v - b t; they have no simple Cauchy-Kovalevskaya form (the aerodynamic coefficients are
tables), so their time derivatives come from a local Picard iteration of the predictor (the
standard ADER treatment of stiff-free sources: Toro & Titarev 2002, Dumbser, Enaux & Toro 2008):

1. Pass 0: the Cauchy-Kovalevskaya predictor of `ader_core` without source (eq 4.26 with T*(t)).
2. Evaluate the predicted v at the m x m space-time Gauss points of every cell and step, and S there.
3. Fit S by the polynomial of degree m - 1 in x and in tau that interpolates those m x m values; its
   Taylor coefficients in tau are the time derivatives S^(k), polynomials in x.
4. Pass p: the predictor again, with d^{k+1}v/dt^{k+1} = (CK transport terms) + S^(k). The local
   error of the predicted v drops by one power of dt per pass (the error of S^(k) is O(dt^(p-k)), it
   enters v with tau^(k+1)); after m passes v is predicted to O(dt^m), as without sources.
5. The finite-volume update adds dt times the space-time average of S over the cell and the step,
   by the m x m Gauss rule (exact to degree 2m - 1 in each variable): local error O(dt^(m+1)), so the
   scheme keeps its order m with the sources.

The work of the dynamic aerodynamic force and the damping loss are integrated by the same m x m
Gauss rule, so the energy balance (`Simulation.frame`) is consistent with the v update.
No source Jacobian is needed: m evaluations of S per step.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from math import factorial

import numpy as np

from solver.schemes import ader_core
from solver.schemes.reconstruct import evaluate, per_row

#: source(v, tau) at the Gauss grid: v (rows, cells, q, j), tau (j,) -> (S, power density, loss density),
#: S of v's shape, the densities summed over rows later.
PointSource = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@cache
def _fits(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverses of the interpolation matrices: x_q^d (local Gauss points) and (tau_j/dt)^k / k!."""
    xq, _ = ader_core.gauss(m)
    k = np.arange(m)
    X = (xq - 0.5)[:, None] ** k[None, :]
    P = xq[:, None] ** k[None, :] / np.array([float(factorial(int(j))) for j in k])[None, :]
    return np.linalg.inv(X), np.linalg.inv(P)


class SourcePredictor:
    """The predictor of steps 1-4 and the average of step 5, for `ader_core.step(source_predictor=...)`.
    After the call, `work` and `loss` hold the step's integrals of the power densities (scaled)."""

    def __init__(self, source: PointSource, ir: np.ndarray | None = None) -> None:
        self.source = source
        #: 1 / rho per row (docs/ice_shedding.md): T^(j) and the sources over rho; None: rho = 1.
        self.ir = ir
        self.work = 0.0
        self.loss = 0.0

    def __call__(self, coef_v: np.ndarray, coef_w: np.ndarray, T: float, ds: float, dt: float, tension_rate):
        m = coef_v.shape[-1]
        xq, wq = ader_core.gauss(m)
        taus = xq * dt  # the time Gauss points (same rule on [0, 1])
        k = np.arange(m)
        tpow = taus[None, :] ** k[:, None] / np.array([float(factorial(int(j))) for j in k])[:, None]  # (k, j)
        fit_x, fit_t = _fits(m)
        Sk = None
        for p in range(m):
            V, W, Tk = ader_core.predictor(coef_v, coef_w, T, ds, tension_rate, Sk, ir=self.ir)
            vals = np.stack([evaluate(Vk, xq - 0.5) for Vk in V], axis=-1)  # (rows, cells, q, k)
            S, power, loss = self.source(vals @ tpow, taus)  # at (rows, cells, q, j)
            if self.ir is not None:  # the accelerations: forces per length over rho (the power stays the forces')
                S = S * self.ir.reshape((-1,) + (1,) * (S.ndim - 1))
            if p < m - 1:
                C = np.einsum("dq,...qj,kj->...dk", fit_x, S, fit_t)  # S = sum C[d, k] x^d (tau/dt)^k / k!
                Sk = [C[..., j] / dt**j for j in range(m)]
        rule = wq[:, None] * wq[None, :]  # (q, j)
        dsr = per_row(ds if np.ndim(ds) == 0 else ds[: power.shape[0]], power.ndim)  # the spans' cell sizes
        self.work = float(dt * np.sum(dsr * power * rule))
        self.loss = float(dt * np.sum(dsr * loss * rule))
        return V, W, Tk, np.einsum("...qj,qj->...", S, rule)
