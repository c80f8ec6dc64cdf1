"""Observed order of every ADER scheme in forced runs (wind + damping), Strang splitting vs sources in
the predictor (`solver/schemes/ader_source.py`).

Case: one span in a 15 m/s wind with strong damping (ratio 0.9 at 1 Hz, c* = 28: the sources must
be large for their coupling error to show above the transport error), starting at the static state
under wind plus a smooth perturbation (two loops, 0.3 m vertical, 0.1 m across), t* in [0, 0.8],
dt* = 0.4 / cells (fixed Courant number, c dt/ds about 0.4). Self-convergence on cells = 16, 32, 64,
128: the differences d_n = q_n - q_2n of
- the tension history T*(t) at t* = k / 40 (k = 0..32), max norm, over the whole run and over t* >= 0.2
  (k >= 8): the initial data meet v = b t* at the span ends only to low order (the perturbation changes
  T*, so v_t = T* w_s at the corners differs from b), and the start-up transient that this leaves in
  T*(t) near t* = 0 converges at about 2.5 - 3 for every m, sources or not;
- the displacement (Y*, Z*) at s = j / 16 at the end, from the scheme's own cell averages of w
  (Y*(s_j) = ds sum_{i<j} wbar_i, exact; the frames' trapezoid Y* would cap the order at 2);
order = log2(|d_n| / |d_2n|). Aero set: the scenario default (a table, cubic spline); --aero names others
(the steep polynomial "den-hartog-cubic" breaks this case's time step bound).

    /work/venv/bin/python bench/forced_orders.py [--schemes ader3,ader4] [--cells 16,32,64,128]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver import Simulation
from solver.scenario import parse_scenario

T_END = 0.8  # 2 cells steps; a frame (tension sample) every cells / 16 steps: t* = k / 40


def scenario(scheme: str, cells: int, aero: str | None = None):
    wind = {"speed_m_s": 15.0, "alpha0_deg": 40.0}
    if aero is not None:
        wind["aero"] = aero
    doc = {
        "line": {"n_spans": 1, "diameter_m": 0.04},
        "initial": {"perturb_z_m": 0.3, "perturb_y_m": 0.1, "perturb_loops": 2},
        "numerics": {"scheme": scheme, "cells_per_span": cells, "dt_star": 0.4 / cells},
        "run": {"t_end_star": T_END, "every_steps": cells // 16},
        "wind": wind,
        "damping": {"ratio": 0.9, "frequency_hz": 1.0},
    }
    return parse_scenario(doc, "forced-order")


def run(scheme: str, cells: int, method: str, aero: str | None = None, dt_star: float | None = None):
    """(tension history at t* = k / 40, displacement (Y*, Z*) at s = j / 16 at T_END)."""
    sc = scenario(scheme, cells, aero)
    if dt_star is not None:
        sc = sc.with_overrides(dt_star=dt_star, every_steps=round(0.025 / dt_star))
    sim = Simulation(sc)
    sim.scheme.source_method = method
    T = np.array([f.tension_star for f in sim.frames()])
    Y = np.zeros((sim.scheme.w.shape[0], cells + 1))
    Y[:, 1:] = np.cumsum(sim.scheme.w, axis=1) * sim.scheme.ds
    return T, Y[:, :: cells // 16]


def orders(scheme: str, cells: list[int], method: str, aero: str | None = None) -> tuple[list, list, list]:
    """Observed orders (tension history, the same for t* >= 0.2, displacement) between successive pairs."""
    res = [run(scheme, n, method, aero) for n in cells]
    out = []
    for i, first in ((0, 0), (0, 8), (1, 0)):
        d = [np.max(np.abs(res[k][i][first:] - res[k + 1][i][first:])) for k in range(len(res) - 1)]
        out.append([float(np.log2(d[k] / d[k + 1])) for k in range(len(d) - 1)])
    return out[0], out[1], out[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--schemes", default="ader2,ader3,ader3-eno,ader4,ader4-r2,ader5")
    ap.add_argument("--cells", default="16,32,64,128")
    ap.add_argument("--aero", default="table", help="comma-separated: table (the default set) or aero set names")
    a = ap.parse_args()
    cells = [int(x) for x in a.cells.split(",")]
    print(f"cells {cells}; orders between successive pairs (tension history | t* >= 0.2 | displacement)")
    for aero in a.aero.split(","):
        for scheme in a.schemes.split(","):
            for method in ("strang", "predictor"):
                t0 = time.perf_counter()
                res = orders(scheme, cells, method, None if aero == "table" else aero)
                fmt = " | ".join(" ".join(f"{x:5.2f}" for x in o) for o in res)
                print(f"{aero:18s} {scheme:10s} {method:9s} {fmt}   ({time.perf_counter() - t0:.1f} s)", flush=True)


if __name__ == "__main__":
    main()
