"""Measure the ADER targets of issue 3: linear-study orders and the cable (thesis-8m) accuracy/cost.

    python bench/ader_orders.py [--ref-cells 800] [--schemes ader3,ader5] [--cells 25,50,100,200]

1. Observed orders on the thesis's linear study (section 5.1) at the finest CFL-0.8 pair
   (ds 0.05 -> 0.025), both norms (target >= 1.9 for m = 2, >= 2.9 for m = 3).
2. thesis-8m to t* = 10, CFL 0.9: max |T - T_ref| / (max T_ref - min T_ref) against a fine run of
   ader5 (self-convergence; frames at identical times), energy drift max |E - E0| / |E0|, solver wall
   time; and the thesis's own numerics (upwind, ds = 0.01, dt* = 1e-3) for the wall-time bar.
Takes about a minute (the reference run dominates).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from solver import Simulation, load_scenario
from solver.verification import linear_study as ls


def history(scheme: str, **overrides) -> tuple[np.ndarray, np.ndarray, float]:
    sim = Simulation(load_scenario("thesis-8m").with_overrides(scheme=scheme, **overrides))
    T, E = [], []
    for f in sim.frames():
        T.append(f.tension_star)
        E.append(f.energy_star)
    return np.array(T), np.array(E), sim.stats.solver_wall_s


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ref-cells", type=int, default=800)
    p.add_argument("--schemes", default="upwind,ader2,ader3,ader3-eno,ader4,ader5")
    p.add_argument("--cells", default="25,50,100,200")
    a = p.parse_args()

    print("linear study, finest CFL-0.8 pair (ds 0.05 -> 0.025): observed orders L2, L-inf")
    for m, r in ls.STUDY:
        e1, e2 = ls.run_entry(m, r, 0.05, 0.02), ls.run_entry(m, r, 0.025, 0.01)
        if e1.unstable or e2.unstable:
            print(f"  {ls.label(m, r):10s} unstable")
            continue
        print(f"  {ls.label(m, r):10s} {math.log2(e1.l2 / e2.l2):5.2f} {math.log2(e1.linf / e2.linf):5.2f}")

    M = a.ref_cells
    t0 = time.perf_counter()
    Tref, _, _ = history("ader5", cells_per_span=M, cfl=0.9, every_steps=M // 25)
    swing = Tref.max() - Tref.min()
    print(f"\nthesis-8m, t* in [0, 10]; reference ader5 {M} cells/span, CFL 0.9 ({time.perf_counter() - t0:.0f} s)")
    T, E, wall = history("upwind")
    Ti = np.interp(np.linspace(0, 1, len(Tref)), np.linspace(0, 1, len(T)), T)
    print(
        f"  thesis numerics (upwind, 100 cells, dt* 1e-3): err/swing {np.max(np.abs(Ti - Tref)) / swing:.2e}, "
        f"energy drift {np.max(np.abs(E - E[0])) / abs(E[0]):.2e}, solver wall {wall:.2f} s"
    )
    print(f"  {'scheme':10s} {'cells':>5s} {'err/swing':>10s} {'drift':>9s} {'wall s':>7s}")
    for s in a.schemes.split(","):
        for cells in (int(c) for c in a.cells.split(",")):
            T, E, wall = history(s, cells_per_span=cells, cfl=0.9, every_steps=cells // 25)
            err = np.max(np.abs(T - Tref)) / swing
            print(f"  {s:10s} {cells:5d} {err:10.2e} {np.max(np.abs(E - E[0])) / abs(E[0]):9.2e} {wall:7.2f}")


if __name__ == "__main__":
    main()
