"""Wall time and real-time factor of the thesis cases, with the thesis's numerics and the best schemes.

    python bench/cases_bench.py [--kernels numba|numpy|both]

For every thesis case: compute time (`RunStats.solver_wall_s`, frames only at the start and end) and the
wall time of the whole run with its frames at the scenario's cadence (every 10 steps, no sink), for
- the thesis's numerics: upwind, 100 cells per span, dt* = 1e-3, t* = 10 (10,000 steps);
- modal, 200 modes, and ader3, 400 cells, both at c dt/ds = 0.9 (the two most accurate rows per compute
  of the work-precision table in the README).
Real-time factor = simulated time / compute time. Also the issue's line target: 100 spans of 100 cells,
60 s simulated with ader3. The numba kernels are warmed up (compiled or loaded from the cache) first.
Prints markdown tables. Takes ~1-3 minutes with numba (numpy: much longer for ader3).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solver import Simulation, load_scenario  # noqa: E402
from solver.errors import InputError  # noqa: E402

CASES = ("thesis-steady", "thesis-8m", "thesis-6m", "thesis-15m", "thesis-asym")
THESIS = dict(scheme="upwind", cells_per_span=100, dt_star=1e-3, t_end_star=10.0)
RUNS = {
    "thesis numerics (upwind 100, dt*=1e-3)": THESIS,
    "modal 200, cfl 0.9": dict(scheme="modal", cells_per_span=200, cfl=0.9, t_end_star=10.0),
    "ader3 400, cfl 0.9": dict(scheme="ader3", cells_per_span=400, cfl=0.9, t_end_star=10.0),
}


def measure(sc) -> tuple[float, float, float, int]:
    """(compute s, wall s with frames every 10 steps, simulated s, steps)."""
    sim = Simulation(sc.with_overrides(every_steps=10**9))
    for _ in sim.frames():
        pass
    compute = sim.stats.solver_wall_s
    sim2 = Simulation(sc.with_overrides(every_steps=10))
    t0 = time.perf_counter()
    for _ in sim2.frames():
        pass
    wall = time.perf_counter() - t0
    return compute, wall, sim.statics.seconds(sim.n_steps * sim.dt_star), sim.n_steps


def long_line(spans: int = 100, cells: int = 100, t_end_s: float = 60.0):
    sc = load_scenario("thesis-8m")
    sc = dataclasses.replace(sc, line=dataclasses.replace(sc.line, n_spans=spans), initial=(sc.initial[0],) * spans)
    return sc.with_overrides(scheme="ader3", cells_per_span=cells, cfl=0.9, t_end_s=t_end_s, every_steps=10**9)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernels", default="numba", choices=("numba", "numpy", "both"))
    ap.add_argument("--skip-line", action="store_true", help="skip the 100-span line")
    a = ap.parse_args()
    kinds = ("numpy", "numba") if a.kernels == "both" else (a.kernels,)
    for k in kinds:
        os.environ["GALLOP_KERNELS"] = k
        for ov in RUNS.values():  # warm-up
            list(Simulation(load_scenario("thesis-8m").with_overrides(**{**ov, "t_end_star": 0.01})).frames())
        print(f"\n### kernels = {k}\n")
        print("| case | numerics | steps | simulated | compute | real-time factor | wall with frames |")
        print("|---|---|---|---|---|---|---|")
        for case in CASES:
            for label, ov in RUNS.items():
                if k == "numpy" and ov["scheme"] == "ader3" and case != "thesis-8m":
                    continue  # minutes each in numpy; one case shows the ratio
                sc = load_scenario(case).with_overrides(**ov)
                try:
                    Simulation(sc)
                except InputError:  # ader3 refuses a cable released slack: its ENO sibling runs it
                    sc, label = sc.with_overrides(scheme="ader3-eno"), f"{label} (ader3-eno: released slack)"
                compute, wall, sim_s, steps = measure(sc)
                print(f"| {case} | {label} | {steps} | {sim_s:.2f} s | {compute * 1e3:.1f} ms | {sim_s / compute:.0f}x "
                      f"| {wall * 1e3:.0f} ms |", flush=True)  # fmt: skip
        if not a.skip_line:
            sim = Simulation(long_line())
            for _ in sim.frames():
                pass
            cells = sim.scheme.v.size
            c = sim.stats.solver_wall_s
            print(f"\n100 spans x 100 cells, 60 s simulated, ader3 cfl 0.9 ({k}): {sim.n_steps} steps, "
                  f"compute {c:.2f} s, "
                  f"{sim.n_steps * cells / c:.3g} cell-updates/s, real-time factor {60.0 / c:.1f}x")  # fmt: skip


if __name__ == "__main__":
    main()
