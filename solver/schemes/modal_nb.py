"""Compiled (numba) kernels of the modal reference scheme (`modal.py`): the RK4 step of the sine
coefficients with the tension law at every stage, the tension, and a multi-step driver.

Flat arrays of length n_spans * K (span-major), as in `Modal.step`; sums run sequentially (numpy's
dot products use BLAS), so the two versions agree to round-off.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.model.physics_nb import tension as tension_law


@njit(cache=True)
def _accel(z, k2, g, g8, w2_static, S0, n_spans, mu, ir, out):  # pragma: no cover - compiled
    """z'' (`Modal._accel`); ir: 1 / rho per coefficient (span n's modes feel T+ / rho_n)."""
    dg = 0.0
    dk = 0.0
    for i in range(z.size):
        dg += z[i] * g[i]
        dk += z[i] * z[i] * k2[i]
    w2 = w2_static - 8.0 * dg + 0.5 * dk
    T = tension_law(S0, w2, n_spans)
    Tp_all = T if T > 0.0 else 0.0
    for i in range(z.size):
        Tp = Tp_all * ir[i]
        out[i] = (Tp - mu) * g8[i] - Tp * k2[i] * z[i]


@njit(cache=True)
def step(z, zt, h, k2, g, g8, w2_static, S0, n_spans, mu, ir):  # pragma: no cover - compiled
    """One classical RK4 step of (z, z') in place (flat arrays)."""
    n = z.size
    a1, a2, a3, a4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    v2, v3, v4, y = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _accel(z, k2, g, g8, w2_static, S0, n_spans, mu, ir, a1)
    for i in range(n):
        v2[i] = zt[i] + 0.5 * h * a1[i]
        y[i] = z[i] + 0.5 * h * zt[i]
    _accel(y, k2, g, g8, w2_static, S0, n_spans, mu, ir, a2)
    for i in range(n):
        v3[i] = zt[i] + 0.5 * h * a2[i]
        y[i] = z[i] + 0.5 * h * v2[i]
    _accel(y, k2, g, g8, w2_static, S0, n_spans, mu, ir, a3)
    for i in range(n):
        v4[i] = zt[i] + h * a3[i]
        y[i] = z[i] + h * v3[i]
    _accel(y, k2, g, g8, w2_static, S0, n_spans, mu, ir, a4)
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
    return tension_law(S0, total, n_spans)


# -- the run driver's functions (`solver.run.compiled_loop.run`): state (z, zt) flat, prm (k2, g, g8, w2_static,
# S0, n_spans, mu, sin, kcos, kc0, kc1, s, ir) with the node tables sin[k, j] = sin(k pi s_j), kcos = k pi cos(..) --
@njit(cache=True)
def run_step(state, prm, T, t, dt, w0, w1):  # pragma: no cover - compiled
    """One RK4 step and the modes' tension: (T*, 0, 0)."""
    z, zt = state
    k2, g, g8, w2_static, S0, n_spans, mu = prm[:7]
    K = prm[9].size
    step(z, zt, dt, k2, g, g8, w2_static, S0, n_spans, mu, prm[12])
    run_ends(state, prm, w0, w1)
    return tension(z, g[:K], k2[:K], S0, n_spans), 0.0, 0.0


@njit(cache=True, inline="always")
def run_ends(state, prm, w0, w1):  # pragma: no cover - compiled
    """The end slopes w~(0) = -4 + z . kc0 and w~(1) = 4 + z . kc1 per span (`Modal._end_weights`: the strips'
    weights of `cable.end_slopes` on the node values)."""
    z = state[0]
    kc0, kc1 = prm[9], prm[10]
    K = kc0.size
    for i in range(w0.size):
        a = 0.0
        b = 0.0
        for k in range(K):
            a += z[i * K + k] * kc0[k]
            b += z[i * K + k] * kc1[k]
        w0[i] = -4.0 + a
        w1[i] = 4.0 + b


@njit(cache=True)
def run_nodes(state, prm, t, vn, wn):  # pragma: no cover - compiled
    """v = zt . sin + 8 mu t (exact 8 mu t at the ends), w = 8 s - 4 + z . kcos at the nodes (`Modal.nodes`)."""
    z, zt = state
    mu, sin, kcos, s = prm[6], prm[7], prm[8], prm[11]
    K, n1 = sin.shape
    vb = 8.0 * mu * t
    for i in range(vn.shape[0]):
        for j in range(n1):
            a = 0.0
            b = 0.0
            for k in range(K):
                a += zt[i * K + k] * sin[k, j]
                b += z[i * K + k] * kcos[k, j]
            vn[i, j] = a + vb
            wn[i, j] = (8.0 * s[j] - 4.0) + b
        vn[i, 0] = vb
        vn[i, n1 - 1] = vb
