"""Compiled (numba) frame building: the arrays of `Simulation.frame` from the node values in one call.

The same formulas as the numpy code of `Simulation.frame` (Algorithm 1 steps 6-8: `model.reconstruct_Y`,
`model.reconstruct_X`, the strings, `model.energy_star` / `forcing.energy_star_3d`, `forcing.static_work`),
written in its order; only the sums over nodes run sequentially (numpy sums pairwise), so the two
agree to round-off. numpy stays the reference (`GALLOP_KERNELS=numpy`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.model.physics_nb import end_slope
from solver.model.physics_nb import pull as support_pull


@njit(cache=True)
def _trapezoid(dens, i, h):  # pragma: no cover - compiled
    n1 = dens.shape[1]
    acc = 0.0
    for j in range(n1):
        acc += dens[i, j]
    return h * (acc - 0.5 * (dens[i, 0] + dens[i, n1 - 1]))


@njit(cache=True)
def frame_arrays(v, w, T, t_star, work0, loss, step, head, tail, units, cable, ends, swing, pull, towers, scal):  # noqa: E501  # pragma: no cover
    """Fill cable (N, M+1, 3), ends (N-1, 3), swing (N-1,), pull (N-1,) [N], towers (N+1, 3) [N] (the tower loads of
    `cable.tower_loads_N`: vertical, longitudinal, transverse) and scal (11,), the frame's
    numbers in `frames.SCALARS` order (what `FrameBatch.frame` builds the Frame from).
    v, w: node values (N rows, or 2N when forced: vertical then across); T, t_star: the frame's T* and t*;
    work0, loss: the dynamic aerodynamic work and the damping loss since t = 0 (scaled); step: the
    frame's step. head = (N, forced, ds per row (N,), sigma, lengths, s, L, x scale, y scale, string
    length a, tower x, rate per row (v = rate t*), mu), tail = (Y0, Z0, fz0, fy0) of a forced run and the mass
    ratio per span rho (N,) (the kinetic and potential energy carry it, docs/ice_shedding.md section 4),
    units = (T_ref [N], omega_ref [1/s], Lambda, energy scale [J], pull scale T_ref eps [N]: the physical
    slope is dz/dx = eps w, MODEL.md section 2a) (`Simulation._frame_constants`). The support pull takes the end
    slopes over the strips next to the supports (`physics_nb.end_slope`, `cable.end_slopes`), as the flag does.
    Returns (energy integral, largest |drift|, static work of the mean wind since t = 0 (forced), all
    scaled)."""
    N, forced, ds, sigma, lengths, s, L, xs, ys, a, tower_x, rate, mu = head
    Y0, Z0, fz0, fy0, rho = tail
    T_ref, omega_ref, Lambda, e_scale, pull_scale = units[0], units[1], units[2], units[3], units[4]
    rows, n1 = w.shape
    Y = np.empty((rows, n1))
    drift_max = 0.0
    for i in range(rows):
        h = ds[i % N]
        acc = 0.0
        Y[i, 0] = 0.0
        for j in range(1, n1):
            acc += 0.5 * h * (w[i, j] + w[i, j - 1])
            Y[i, j] = acc
        d = Y[i, n1 - 1]
        drift_max = max(drift_max, abs(d))
        for j in range(n1):
            Y[i, j] -= d * s[j]
    # X* (strain integral) and the suspension strings
    X0 = np.empty(N)
    Xe = np.empty((N, n1))
    start = 0.0
    Tp = max(T, 0.0)
    for n in range(N):
        h = ds[n]
        half = 0.0
        Xe[n, 0] = T * (lengths[n] * s[0]) - 0.0 + start
        for j in range(1, n1):
            p, q = w[n, j - 1], w[n, j]
            seg = h * (p * p + p * q + q * q) / 3.0
            if forced:
                p, q = w[N + n, j - 1], w[N + n, j]
                seg += h * (p * p + p * q + q * q) / 3.0
            half += seg
            Xe[n, j] = T * (lengths[n] * s[j]) - 0.5 * half + start
        X0[n] = Xe[n, 0]
        start = Xe[n, n1 - 1] - sigma[n]
    end_z = np.zeros(N + 1)
    for k in range(N - 1):
        delta = xs * X0[k + 1]
        lift = a - math.sqrt(max(a * a - delta * delta, 0.0))
        end_z[k + 1] = lift
        ends[k, 0] = tower_x[k + 1] + delta
        ends[k, 1] = 0.0
        ends[k, 2] = lift
        swing[k] = math.degrees(math.asin(min(max(delta / a, -1.0), 1.0)))
    for k in range(N + 1):  # tower loads (`cable.tower_loads_N`, the same order of operations)
        left = end_slope(w, k - 1, True) if k > 0 else 0.0
        right = end_slope(w, k, False) if k < N else 0.0
        towers[k, 0] = support_pull(T, left, right) * pull_scale
        towers[k, 2] = 0.0
        if forced:
            left = end_slope(w, N + k - 1, True) if k > 0 else 0.0
            right = end_slope(w, N + k, False) if k < N else 0.0
            towers[k, 2] = -support_pull(T, left, right) * pull_scale
        if k == 0 or k == N:
            towers[k, 1] = Tp * T_ref if k == 0 else -Tp * T_ref
        else:
            towers[k, 1] = towers[k, 0] * math.tan(math.radians(swing[k - 1]))
    for k in range(N - 1):  # the support pull is an inner tower's vertical load
        pull[k] = towers[k + 1, 0]
    for n in range(N):
        for j in range(n1):
            cable[n, j, 0] = tower_x[n] + L * lengths[n] * s[j] + xs * Xe[n, j]
            cable[n, j, 1] = ys * Y[N + n, j] if forced else 0.0
            cable[n, j, 2] = ys * Y[n, j] + end_z[n] * (1.0 - s[j]) + end_z[n + 1] * s[j]
    # energy (MODEL.md section 3) and the mean wind's work
    dens = np.empty((N, n1))
    energy = 0.0
    work = 0.0
    for n in range(N):
        for j in range(n1):
            yt = v[n, j] - rate[n] * t_star
            e = 0.5 * yt * yt
            if forced:
                zt = v[N + n, j] - rate[N + n] * t_star
                e = 0.5 * (yt * yt + zt * zt)
            dens[n, j] = rho[n] * (e + 8.0 * mu * Y[n, j])  # a mass ratio per span (docs/ice_shedding.md)
        energy += _trapezoid(dens, n, ds[n])
        if forced:
            for j in range(n1):
                dens[n, j] = fz0 * (Y[n, j] - Y0[n, j]) + fy0 * (Y[N + n, j] - Z0[n, j])
            work += _trapezoid(dens, n, ds[n])
    work += work0
    # the frame's numbers (Frame.of_row, MODEL.md section 3: E = integral + Lambda T+^2 / 2)
    E = energy + 0.5 * Lambda * Tp * Tp
    scal[0] = step
    scal[1] = 1.0 if T <= 0.0 else 0.0
    scal[2] = t_star / omega_ref
    scal[3] = t_star
    scal[4] = Tp * T_ref
    scal[5] = T
    scal[6] = E * e_scale
    scal[7] = E
    scal[8] = drift_max
    scal[9] = work * e_scale if forced else 0.0
    scal[10] = loss * e_scale  # unforced: 0, or the energy the shed ice took (`solver.run.shedding_run`)
    return energy, drift_max, work
