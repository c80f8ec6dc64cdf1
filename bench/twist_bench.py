"""The twist (issue 21): what a run with [torsion] costs against the same line without it, in one process.

    python bench/twist_bench.py [--t-end 60]

Prints, for shipped bundle-coupled shortened to --t-end simulated seconds (the whole run's figure scales with it):
the solver's time with [torsion] (the per-step loop, `solver.run.twist_run`), the same line without [torsion] (the
compiled driver), the twist run's time a step, and the whole `gallop run bundle-coupled` command as a process
(start-up, statics, run, summary) at its shipped 300 s.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from dataclasses import replace

from solver import load_scenario, simulate


def solver_s(sc) -> tuple[float, int]:
    sim = simulate(sc)
    start = time.perf_counter()
    for _ in sim.batches():
        pass
    return time.perf_counter() - start, sim.n_steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=60.0)
    a = p.parse_args()
    twisting = load_scenario("bundle-coupled").with_overrides(t_end_s=a.t_end)
    plain = replace(twisting, torsion=None, initial=tuple(replace(s, perturb_twist_deg=0.0) for s in twisting.initial))
    solver_s(plain.with_overrides(t_end_s=0.5))  # compile what runs once
    t_twist, steps = solver_s(twisting)
    t_plain, _ = solver_s(plain)
    print(f"bundle-coupled, {a.t_end:g} s simulated, {steps} steps")
    print(f"  with [torsion]    {t_twist:7.3f} s  ({1e3 * t_twist / steps:.2f} ms a step)")
    print(f"  without [torsion] {t_plain:7.3f} s  (the twist run is {t_twist / t_plain:.0f} x)")
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gallop_viz.cli.main", "run", "bundle-coupled", "--no-progress"],
                   check=True, stdout=subprocess.DEVNULL)  # fmt: skip
    print(f"  gallop run bundle-coupled (300 s simulated), whole process: {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
