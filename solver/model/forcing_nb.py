"""Compiled (numba) source step of `solver.model.forcing` (the RK4 kick of the wind and damping ODE at a
scheme's source points) and the quasi-steady forces of `solver.model.aero` it needs, point by point; the
compiled forced run loops (`schemes/ader_source_nb.py`, `schemes/ader3_source_nb.py`) use the same.

Same arithmetic as the numpy code: the table curves evaluate scipy's own spline pieces (breakpoints x,
coefficients c of `CubicSpline`, summed from the lowest power as scipy's PPoly does, angles clipped to
the table), the polynomial curves use Horner's rule as numpy's polyval does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NONE, TABLE, POLYNOMIAL = 0, 1, 2


# -- aerodynamics at one point -----------------------------------------------------------------------
@njit(cache=True, inline="always")
def _piece(xs, alpha):  # pragma: no cover - compiled
    """(i, a - xs[i]) of the piece i with (xs[i] <= a < xs[i + 1], the
    last piece at the end, a = alpha clipped to the table): a guess for equal spacing, then moved."""
    a = min(max(alpha, xs[0]), xs[xs.size - 1])
    top = xs.size - 2
    lo = min(max(int((a - xs[0]) * ((xs.size - 1) / (xs[xs.size - 1] - xs[0]))), 0), top)
    while lo > 0 and xs[lo] > a:
        lo -= 1
    while lo < top and xs[lo + 1] <= a:
        lo += 1
    return lo, a - xs[lo]


@njit(cache=True, inline="always")
def _poly(c, lo, s):  # pragma: no cover - compiled
    """Piece lo of a scipy PPoly (coefficients c[K, pieces]) at s, summed from the lowest power as PPoly does."""
    res = 0.0
    z = 1.0
    K = c.shape[0]
    for kp in range(K):
        res = res + c[K - kp - 1, lo] * z * 1.0
        if kp < K - 1:
            z *= s
    return res


@njit(cache=True, inline="always")
def _horner(p, x):  # pragma: no cover - compiled
    """numpy's polyval order of a polynomial of ascending coefficients p ."""
    r = p[p.size - 1]
    for i in range(p.size - 2, -1, -1):
        r = p[i] + r * x
    return r


@njit(cache=True, inline="always")
def _coeffs(kind, alpha, xs, ccl, ccd, pcl, pcd, alpha_ref):  # pragma: no cover - compiled
    """(C_L, C_D) at alpha (for a table, one piece search for both curves)."""
    if kind == POLYNOMIAL:
        return _horner(pcl, alpha - alpha_ref), _horner(pcd, alpha - alpha_ref)
    lo, s = _piece(xs, alpha)
    return _poly(ccl, lo, s), _poly(ccd, lo, s)


@njit(cache=True, inline="always")
def _force(y, z, aero, prm):  # pragma: no cover - compiled
    """Dynamic aerodynamic accelerations (f_y - f_y0, f_z - f_z0), scaled, at scaled velocities
    Z*_t = y (across), Y*_t = z (vertical): `Forcing.accelerations`."""
    kind, xs, ccl, ccd, pcl, pcd = aero
    alpha_ref, U, rho, d, alpha0, c_star, vel_scale, force_scale, fy0, fz0 = prm
    if kind == NONE or not U > 0.0:
        return 0.0, 0.0
    vry = U - vel_scale * y
    vrz = -(vel_scale * z)
    speed = math.hypot(vry, vrz)
    alpha = alpha0 + math.atan2(vrz, vry)
    cl, cd = _coeffs(kind, alpha, xs, ccl, ccd, pcl, pcd, alpha_ref)
    q = 0.5 * rho * d * speed
    return q * (cd * vry - cl * vrz) * force_scale - fy0, q * (cd * vrz + cl * vry) * force_scale - fz0


# -- the RK4 source step of Strang splitting (`Forcing.kick`) -----------------------------------------
@njit(cache=True)
def kick(vp, wp, b, N, tau, aero, prm, dv, ks):  # pragma: no cover - compiled
    """RK4 of the source ODE over tau at the source points: vp (rows, P) v there, wp (N, P) the weights
    of the spans' integrals, b (rows,) vb_rate t*. Writes the increments of v into dv (rows, P) and
    returns (work, loss) as `Forcing.kick` does; ks: scratch (12, N, P)."""
    P = vp.shape[1]
    c_star = prm[5]
    yt0, zt0, ys, zs = ks[0], ks[1], ks[2], ks[3]
    for i in range(N):
        for j in range(P):
            zt0[i, j] = vp[i, j] - b[i]
            yt0[i, j] = vp[N + i, j] - b[N + i]
    pw = np.empty(4)
    ls = np.empty(4)
    for st in range(4):
        ky, kz = ks[4 + st], ks[8 + st]
        if st == 0:
            for i in range(N):
                for j in range(P):
                    ys[i, j], zs[i, j] = yt0[i, j], zt0[i, j]
        else:
            h = tau if st == 3 else 0.5 * tau
            py, pz = ks[3 + st], ks[7 + st]
            for i in range(N):
                for j in range(P):
                    ys[i, j] = yt0[i, j] + h * py[i, j]
                    zs[i, j] = zt0[i, j] + h * pz[i, j]
        power = 0.0
        loss = 0.0
        for i in range(N):
            p_ = 0.0
            l_ = 0.0
            for j in range(P):
                y, z = ys[i, j], zs[i, j]
                fy, fz = _force(y, z, aero, prm)
                dy, dz = -c_star * y, -c_star * z
                p_ += (fy * y + fz * z) * wp[i, j]
                l_ += -(dy * y + dz * z) * wp[i, j]
                ky[i, j], kz[i, j] = fy + dy, fz + dz
            power += p_
            loss += l_
        pw[st], ls[st] = power, loss
    c = tau / 6.0
    for i in range(N):
        for j in range(P):
            dv[i, j] = c * (ks[8, i, j] + 2.0 * ks[9, i, j] + 2.0 * ks[10, i, j] + ks[11, i, j])
            dv[N + i, j] = c * (ks[4, i, j] + 2.0 * ks[5, i, j] + 2.0 * ks[6, i, j] + ks[7, i, j])
    return c * (pw[0] + 2.0 * pw[1] + 2.0 * pw[2] + pw[3]), c * (ls[0] + 2.0 * ls[1] + 2.0 * ls[2] + ls[3])
