"""A long line of tension sections: 100 spans (250-420 m, random) in 20 sections of 5, iced drake, each
section strung to its own tension (26-34 kN), ader3 40 cells per span, 60 s simulated; once released at
0.9 x the static shape (no wind) and once galloping in a 12 m/s wind (3-D, damping).

    python bench/sections_bench.py [--sections 20] [--spans-per-section 5] [--t-end 60]

Prints steps, frames, wall and solver time (one core). Not part of the test suite.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solver import simulate  # noqa: E402
from solver.scenario import parse_scenario  # noqa: E402


def document(n_sections: int, per: int, t_end: float, wind: bool, seed: int = 1) -> dict:
    rng = np.random.default_rng(seed)
    sections = [
        {"spans_m": [float(round(x)) for x in rng.uniform(250, 420, per)], "tension_N": float(rng.uniform(26e3, 34e3))}
        for _ in range(n_sections)
    ]
    doc = {
        "name": "long-line",
        "line": {"conductor": "drake", "ice_thickness_m": 0.025, "string_length_m": 3.5, "section": sections},
        "initial": {"perturb_z_m": 0.2, "perturb_loops": 2} if wind else {"factor": 0.9},
        "numerics": {"scheme": "ader3", "cells_per_span": 40, "cfl": 0.9},
        "run": {"t_end_s": t_end, "every_s": 0.1},
    }
    if wind:
        doc["wind"] = {"speed_m_s": 12.0, "aero": "iced-crescent-illustrative", "alpha0_deg": 40.0}
        doc["damping"] = {"ratio": 0.005, "frequency_hz": 0.3}
    return doc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", type=int, default=20)
    ap.add_argument("--spans-per-section", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=60.0)
    a = ap.parse_args()
    for wind in (False, True):
        sc = parse_scenario(document(a.sections, a.spans_per_section, a.t_end, wind), "long-line")
        list(simulate(sc.with_overrides(t_end_s=0.5)).frames())  # compile / load the kernels
        t0 = time.perf_counter()
        sim = simulate(sc)
        n = sum(1 for _ in sim.frames())
        wall = time.perf_counter() - t0
        kind = "12 m/s wind, 3-D" if wind else "free, 2-D"
        print(
            f"{kind}: {sc.n_spans_total} spans in {len(sc.sections)} sections, {sim.n_steps} steps of "
            f"{sim.dt_s * 1e3:.1f} ms, {n} frames: wall {wall:.2f} s, solver {sim.stats.solver_wall_s:.2f} s "
            f"(real-time factor {a.t_end / sim.stats.solver_wall_s:.0f}x), peak tension "
            f"{sim.stats.tension_max_star * sim.statics.T_ref:.0f} N"
        )


if __name__ == "__main__":
    main()
