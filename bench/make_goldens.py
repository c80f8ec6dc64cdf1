"""Regenerate the golden recordings in recordings/golden/ (on purpose: after a deliberate change
of the numerics, never to make a failing test pass without knowing why).

    python bench/make_goldens.py            # all thesis cases
    python bench/make_goldens.py thesis-8m  # one case

Settings (documented in recordings/README.md): the shipped thesis scenarios with the thesis's
numerics forced - upwind, 100 cells per span (ds = 0.01), dt* = 1e-3, t* = 10 - scalars at every
output frame (every 10 steps, 1001 frames) and geometry every GEOMETRY_EVERY-th frame.
Prints each case's size, peak tension and wall time.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario

CASES = ("thesis-steady", "thesis-8m", "thesis-6m", "thesis-15m", "thesis-asym")
THESIS_NUMERICS = dict(scheme="upwind", cells_per_span=100, dt_star=1e-3, t_end_star=10.0, every_steps=10)
GEOMETRY_EVERY = 10
FOLDER = Path(__file__).resolve().parent.parent / "recordings" / "golden"


def golden_path(case: str) -> Path:
    return FOLDER / f"{case}.mcap"


def make(case: str) -> Path:
    scenario = load_scenario(case).with_overrides(**THESIS_NUMERICS)
    sim = Simulation(scenario)
    path = golden_path(case)
    sink = McapSink(
        path,
        scenario=scenario,
        overrides=THESIS_NUMERICS,
        command=["python", "bench/make_goldens.py", case],
        geometry_every=GEOMETRY_EVERY,
    )
    start = time.perf_counter()
    peak = 0.0
    for f in run_to_sinks(sim.info(), sim.frames(), [sink], sim.stats):
        peak = max(peak, f.tension_N)
    wall = time.perf_counter() - start
    size = path.stat().st_size / 1e6
    print(
        f"{case:14s} {path.relative_to(FOLDER.parent.parent)}  {size:.2f} MB  {sink.frames} frames "
        f"({sink.geometry_frames} with geometry)  peak {peak:.1f} N  {wall:.2f} s"
    )
    return path


def main(argv: list[str]) -> int:
    cases = argv or list(CASES)
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        print(f"unknown case(s) {', '.join(unknown)}; choose from {', '.join(CASES)}", file=sys.stderr)
        return 2
    FOLDER.mkdir(parents=True, exist_ok=True)
    total = sum(make(c).stat().st_size for c in cases)
    print(f"total          {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
