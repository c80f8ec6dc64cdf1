"""Compiled (numba) kernels of the modal reference scheme (`modal.py`): the RK4 step of the sine
coefficients with the tension law at every stage, the tension, and a multi-step driver.

Flat arrays of length n_spans * K (span-major), as in `Modal.step`; sums run sequentially (numpy's
dot products use BLAS), so the two versions agree to round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.schemes.upwind_nb import NONFINITE, OK, UNSTABLE


@njit(cache=True)
def _accel(z, k2, g, g8, w2_static, S0, n_spans, mu, out):  # pragma: no cover - compiled
    dg = 0.0
    dk = 0.0
    for i in range(z.size):
        dg += z[i] * g[i]
        dk += z[i] * z[i] * k2[i]
    w2 = w2_static - 8.0 * dg + 0.5 * dk
    T = S0 + w2 / (2.0 * n_spans)
    Tp = T if T > 0.0 else 0.0
    for i in range(z.size):
        out[i] = (Tp - mu) * g8[i] - Tp * k2[i] * z[i]


@njit(cache=True)
def step(z, zt, h, k2, g, g8, w2_static, S0, n_spans, mu):  # pragma: no cover - compiled
    """One classical RK4 step of (z, z') in place (flat arrays)."""
    n = z.size
    a1, a2, a3, a4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    v2, v3, v4, y = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _accel(z, k2, g, g8, w2_static, S0, n_spans, mu, a1)
    for i in range(n):
        v2[i] = zt[i] + 0.5 * h * a1[i]
        y[i] = z[i] + 0.5 * h * zt[i]
    _accel(y, k2, g, g8, w2_static, S0, n_spans, mu, a2)
    for i in range(n):
        v3[i] = zt[i] + 0.5 * h * a2[i]
        y[i] = z[i] + 0.5 * h * v2[i]
    _accel(y, k2, g, g8, w2_static, S0, n_spans, mu, a3)
    for i in range(n):
        v4[i] = zt[i] + h * a3[i]
        y[i] = z[i] + h * v3[i]
    _accel(y, k2, g, g8, w2_static, S0, n_spans, mu, a4)
    for i in range(n):
        z[i] = z[i] + (h / 6.0) * (zt[i] + 2.0 * (v2[i] + v3[i]) + v4[i])
        zt[i] = zt[i] + (h / 6.0) * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i])


@njit(cache=True)
def tension(z, g_modes, k2_modes, S0, n_spans):  # pragma: no cover - compiled
    """T* = S0 + (1/(2N)) sum_n (16/3 - 8 z_n . g + (1/2) z_n^2 . k^2 pi^2) (ModalCable.w2_per_span)."""
    K = g_modes.size
    total = 0.0
    for s in range(n_spans):
        dg = 0.0
        dk = 0.0
        for k in range(K):
            x = z[s * K + k]
            dg += x * g_modes[k]
            dk += x * x * k2_modes[k]
        total += 16.0 / 3.0 - 8.0 * dg + 0.5 * dk
    return S0 + total / (2.0 * n_spans)


@njit(cache=True)
def advance(z, zt, T, n, h, k2, g, g8, w2_static, S0, n_spans, mu, ds, limit, kc0, kc1, Ts, first_neg):  # noqa: E501  # pragma: no cover
    """n steps with the tension law; pulls from w(0) = -4 + z . kc0, w(1) = 4 + z . kc1 per span.
    Same outputs and status codes as `upwind_nb.advance`."""
    K = kc0.size
    g_modes, k2_modes = g[:K], k2[:K]
    for i in range(n):
        c = math.sqrt(T) if T > 0.0 else 0.0
        if c * h / ds > limit * (1.0 + 1e-12):
            return i, UNSTABLE
        step(z, zt, h, k2, g, g8, w2_static, S0, n_spans, mu)
        T = tension(z, g_modes, k2_modes, S0, n_spans)
        Ts[i] = T
        if not math.isfinite(T):
            return i, NONFINITE
        Tp = max(T, 0.0)
        for s in range(n_spans - 1):
            if first_neg[s] < 0:
                right = 0.0
                left = 0.0
                for k in range(K):
                    right += z[s * K + k] * kc1[k]
                    left += z[(s + 1) * K + k] * kc0[k]
                if Tp * ((4.0 + right) - (-4.0 + left)) < 0.0:
                    first_neg[s] = i
    return n, OK
