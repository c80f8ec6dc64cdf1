"""Compiled (numba) source step of `solver.model.forcing`: the RK4 kick of the wind and damping ODE at a
scheme's source points (Strang splitting, `Forcing.kick`). The force itself is `physics_nb.forces`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.model.physics_nb import forces, source


@njit(cache=True)
def kick(vp, wp, b, N, tau, aero, prm, dv, ks):  # pragma: no cover - compiled
    """RK4 of the source ODE over tau at the source points: vp (rows, P) v there, wp (N, P) the weights
    of the spans' integrals, b (rows,) vb_rate t*. Writes the increments of v into dv (rows, P) and
    returns (work, loss) as `Forcing.kick` does; ks: scratch (12, N, P). Every span of the reference mass."""
    return kick_rho(vp, wp, b, N, tau, aero, prm, dv, ks, np.ones(N))


@njit(cache=True)
def kick_rho(vp, wp, b, N, tau, aero, prm, dv, ks, ir):  # pragma: no cover - compiled
    """`kick` with ir = 1 / rho per span (docs/ice_shedding.md): the accelerations are the forces per length
    over rho, the work and loss densities the forces times the velocities."""
    P = vp.shape[1]
    c_star = prm[5]
    yt0, zt0, ys, zs = ks[0], ks[1], ks[2], ks[3]
    for i in range(N):
        for j in range(P):
            zt0[i, j] = vp[i, j] - b[i]
            yt0[i, j] = vp[N + i, j] - b[N + i]
    pw = np.empty(4)
    ls = np.empty(4)
    FY, FZ, A, SP = np.empty(N * P), np.empty(N * P), np.empty(N * P), np.empty(N * P)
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
        forces(ys.reshape(N * P), zs.reshape(N * P), FY, FZ, A, SP, aero, prm)
        power = 0.0
        loss = 0.0
        for i in range(N):
            p_ = 0.0
            l_ = 0.0
            for j in range(P):
                y, z = ys[i, j], zs[i, j]
                fy, fz = FY[i * P + j], FZ[i * P + j]
                sy, sz, pw_, ls_ = source(y, z, fy, fz, c_star)
                p_ += pw_ * wp[i, j]
                l_ += ls_ * wp[i, j]
                ky[i, j], kz[i, j] = sy * ir[i], sz * ir[i]
            power += p_
            loss += l_
        pw[st], ls[st] = power, loss
    c = tau / 6.0
    for i in range(N):
        for j in range(P):
            dv[i, j] = c * (ks[8, i, j] + 2.0 * ks[9, i, j] + 2.0 * ks[10, i, j] + ks[11, i, j])
            dv[N + i, j] = c * (ks[4, i, j] + 2.0 * ks[5, i, j] + 2.0 * ks[6, i, j] + ks[7, i, j])
    return c * (pw[0] + 2.0 * pw[1] + 2.0 * pw[2] + pw[3]), c * (ls[0] + 2.0 * ls[1] + 2.0 * ls[2] + ls[3])
