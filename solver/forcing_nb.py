"""Compiled (numba) source step of `solver.forcing` (the RK4 kick of the wind and damping ODE at a
scheme's source points) and the quasi-steady forces of `solver.aero` it needs.

Same arithmetic as the numpy code: the table curves evaluate scipy's own spline pieces (breakpoints x,
coefficients c of `CubicSpline`, summed from the lowest power as scipy's PPoly does, angles clipped to
the table), the polynomial curves use Horner's rule as numpy's polyval does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NONE, TABLE, POLYNOMIAL = 0, 1, 2


@njit(cache=True)
def _curve(kind, alpha, xs, c, p, alpha_ref):  # pragma: no cover - compiled
    if kind == POLYNOMIAL:
        x = alpha - alpha_ref
        r = p[p.size - 1]
        for i in range(p.size - 2, -1, -1):
            r = p[i] + r * x
        return r
    a = min(max(alpha, xs[0]), xs[xs.size - 1])
    lo, hi = 0, xs.size - 2  # the piece i with xs[i] <= a < xs[i + 1] (the last piece at the end)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if xs[mid] <= a:
            lo = mid
        else:
            hi = mid - 1
    s = a - xs[lo]
    res = 0.0
    z = 1.0
    K = c.shape[0]
    for kp in range(K):
        res = res + c[K - kp - 1, lo] * z * 1.0
        if kp < K - 1:
            z *= s
    return res


@njit(cache=True)
def _rhs(yt, zt, wq, aero, prm, ay, az):  # pragma: no cover - compiled
    """ay, az = dynamic aerodynamic + damping accelerations; returns (power, loss) (forcing.rhs)."""
    kind, xs, ccl, ccd, pcl, pcd = aero
    alpha_ref, U, rho, d, alpha0, c_star, vel_scale, force_scale, fy0, fz0 = prm
    rows, P = yt.shape
    power = 0.0
    loss = 0.0
    for i in range(rows):
        pw = 0.0
        ls = 0.0
        for j in range(P):
            y, z = yt[i, j], zt[i, j]
            fy = fz = 0.0
            if kind != NONE and U > 0.0:
                vry = U - vel_scale * y
                vrz = -(vel_scale * z)
                speed = math.hypot(vry, vrz)
                alpha = alpha0 + math.atan2(vrz, vry)
                cl = _curve(kind, alpha, xs, ccl, pcl, alpha_ref)
                cd = _curve(kind, alpha, xs, ccd, pcd, alpha_ref)
                q = 0.5 * rho * d * speed
                fy = q * (cd * vry - cl * vrz) * force_scale - fy0
                fz = q * (cd * vrz + cl * vry) * force_scale - fz0
            dy, dz = -c_star * y, -c_star * z
            pw += (fy * y + fz * z) * wq[i, j]
            ls += -(dy * y + dz * z) * wq[i, j]
            ay[i, j], az[i, j] = fy + dy, fz + dz
        power += pw
        loss += ls
    return power, loss


@njit(cache=True)
def kick(v, wq, b, N, tau, aero, prm):  # pragma: no cover - compiled
    """RK4 of the source ODE over tau from v at the source points (rows 0..N-1 vertical, N..2N-1
    across; b = vb_rate t* per row; wq: weights per span and point, (N, P) or more rows).
    Returns (dv, work, loss) as `Forcing.kick` computes them."""
    rows, P = v.shape
    zt0, yt0 = np.empty((N, P)), np.empty((N, P))
    for i in range(N):
        for j in range(P):
            zt0[i, j] = v[i, j] - b[i]
            yt0[i, j] = v[N + i, j] - b[N + i]
    ky = np.empty((4, N, P))
    kz = np.empty((4, N, P))
    pw = np.empty(4)
    ls = np.empty(4)
    ys, zs = np.empty((N, P)), np.empty((N, P))
    for st in range(4):
        if st == 0:
            ys[:], zs[:] = yt0, zt0
        else:
            h = tau if st == 3 else 0.5 * tau
            for i in range(N):
                for j in range(P):
                    ys[i, j] = yt0[i, j] + h * ky[st - 1, i, j]
                    zs[i, j] = zt0[i, j] + h * kz[st - 1, i, j]
        pw[st], ls[st] = _rhs(ys, zs, wq, aero, prm, ky[st], kz[st])
    c = tau / 6.0
    dv = np.empty((rows, P))
    for i in range(N):
        for j in range(P):
            dv[i, j] = c * (kz[0, i, j] + 2.0 * kz[1, i, j] + 2.0 * kz[2, i, j] + kz[3, i, j])
            dv[N + i, j] = c * (ky[0, i, j] + 2.0 * ky[1, i, j] + 2.0 * ky[2, i, j] + ky[3, i, j])
    work = c * (pw[0] + 2.0 * pw[1] + 2.0 * pw[2] + pw[3])
    loss = c * (ls[0] + 2.0 * ls[1] + 2.0 * ls[2] + ls[3])
    return dv, work, loss
