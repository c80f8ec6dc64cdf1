"""Aerodynamic force evaluations of the compiled kernels (`physics_nb.forces`, the one compiled force): ns per point.

    python bench/forces_bench.py [--scenario gallop-thesis-10ms] [--points 720]

Velocities of a galloping run (the cell values less the boundary rate, every 50th frame after the
200th), tiled to --points (720: one span's 9 space-time points x 40 cells x 2 rows, one `forces` call of
the ader3 predictor). Times, inside a compiled loop (no dispatch), `physics_nb.forces` (vectorised loops,
the table's pieces selected) on all points at once and one point a call (a piece search per point), checks
both against the numpy force (`Forcing.accelerations`) to 1e-13 and prints the angles' pieces. Medians of
9 runs of 2000 calls.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solver import Simulation, load_scenario  # noqa: E402
from solver.model.physics_nb import forces  # noqa: E402


@njit
def _fused(Y, Z, FY, FZ, A, SP, aero, prm, reps):
    for _ in range(reps):
        forces(Y, Z, FY, FZ, A, SP, aero, prm)


@njit
def _pointwise(Y, Z, FY, FZ, A, SP, aero, prm, reps):
    for _ in range(reps):
        for p in range(Y.size):
            forces(Y[p : p + 1], Z[p : p + 1], FY[p : p + 1], FZ[p : p + 1], A[p : p + 1], SP[p : p + 1], aero, prm)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="gallop-thesis-10ms")
    ap.add_argument("--points", type=int, default=720)
    a = ap.parse_args()
    sim = Simulation(load_scenario(a.scenario))
    N = sim.scenario.line.n_spans
    Ys, Zs = [], []
    for i, _ in enumerate(sim.frames()):
        if i > 200 and i % 50 == 0:
            u = sim.scheme.v - (sim.scheme._rates() * sim.scheme.t_star)[:, None]
            Zs.append(u[:N].ravel().copy())
            Ys.append(u[N:].ravel().copy())
    Y, Z = np.resize(np.concatenate(Ys), a.points), np.resize(np.concatenate(Zs), a.points)
    aero, prm = sim.forcing._nb_args
    n = Y.size
    out = {}
    for name, fn in (("forces, all points", _fused), ("forces, a point a call", _pointwise)):
        FY, FZ, AS = np.empty(n), np.empty(n), np.empty((2, 2 * n))
        fn(Y, Z, FY, FZ, AS[0], AS[1], aero, prm, 10)
        ts = []
        for _ in range(9):
            t0 = time.perf_counter()
            fn(Y, Z, FY, FZ, AS[0], AS[1], aero, prm, 2000)
            ts.append((time.perf_counter() - t0) / 2000 / n * 1e9)
        out[name] = (statistics.median(ts), FY.copy(), FZ.copy())
    (t1, y1, z1), (t2, y2, z2) = out.values()
    ay, az = sim.forcing.accelerations(Y, Z)[:2]
    err = max(np.max(np.abs(y - ay)) / np.max(np.abs(ay)) for y in (y1, y2))
    err = max(err, max(np.max(np.abs(z - az)) / np.max(np.abs(az)) for z in (z1, z2)))
    alpha = prm[4] + np.arctan2(-prm[6] * Z, prm[1] - prm[6] * Y)
    pieces = np.unique(np.clip(np.searchsorted(aero[1], alpha, side="right") - 1, 0, aero[1].size - 2))
    print(f"points       {n} ({a.scenario}), angles {np.degrees(alpha.min()):.1f}..{np.degrees(alpha.max()):.1f} deg, "
          f"table pieces {pieces.tolist()}")  # fmt: skip
    for name, (t, _, _) in out.items():
        print(f"{name:28s} {t:6.2f} ns/point")
    print(f"ratio        {t2 / t1:.2f}x; largest difference from numpy {err:.1e} of the force")
    assert err < 1e-13


if __name__ == "__main__":
    main()
