"""Lines of several conductors (issue 20): what a run costs against one conductor, measured in one process.

    python bench/conductors_bench.py [--t-end 60]

Prints, for the shipped cases shortened to --t-end simulated seconds (the whole runs' figures scale with it):
the solver's batches of gallop-thesis-10ms (one conductor), phase-vertical (4), phase-horizontal (5) and
phase-vertical-spacers (4 conductors, 8 spacers: the coupled per-step loop), each the best of --repeat runs,
and the pair distances' share (`solver.run.clearance.pair_clearance`, a batch at once) on phase-horizontal.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver import load_scenario, simulate
from solver.run.clearance import pair_clearance


def run_s(name: str, t_end: float, repeat: int) -> tuple[float, int]:
    best, frames = float("inf"), 0
    for _ in range(repeat):
        sim = simulate(load_scenario(name).with_overrides(t_end_s=t_end))
        start = time.perf_counter()
        frames = sum(len(b) for b in sim.batches())
        best = min(best, time.perf_counter() - start)
    return best, frames


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=60.0)
    p.add_argument("--repeat", type=int, default=2)
    a = p.parse_args()
    simulate(load_scenario("phase-vertical-spacers").with_overrides(t_end_s=0.5))  # compile what runs once
    one, _ = run_s("gallop-thesis-10ms", a.t_end, a.repeat)
    print(f"gallop-thesis-10ms (1 conductor)       {one:7.3f} s")
    for name, n in (("phase-vertical", 4), ("phase-horizontal", 5), ("phase-vertical-spacers", 4)):
        t, frames = run_s(name, a.t_end, 1 if "spacers" in name else a.repeat)
        print(f"{name:<24s} ({n} conductors) {t:7.3f} s = {t / one:5.1f} x one conductor ({frames} frames)")
    sim = simulate(load_scenario("phase-horizontal").with_overrides(t_end_s=a.t_end))
    batches = list(sim.batches())
    cable = np.concatenate([b.cable_xyz for b in batches])
    start = time.perf_counter()
    pair_clearance(cable, sim.geometry)
    t = time.perf_counter() - start
    print(f"pair distances, phase-horizontal (10 pairs): {1e6 * t / len(cable):.0f} us a frame")


if __name__ == "__main__":
    main()
