"""Cell-updates per second of every scheme inside the real solver, numpy and numba side by side.

    python bench/kernels_bench.py [--budget 0.4] [--schemes upwind,ader3,...] [--sizes 2x100,2x1000,100x100]
    python bench/kernels_bench.py --ader3 [--repeats 3]   # ader3: general numba kernels vs ader3_nb
    python bench/kernels_bench.py --ader-all [--repeats 3]   # every ADER scheme: general vs fast kernels

Each measurement is a `Simulation` of thesis-8m (spans x cells changed; the thesis's initial shape on
every span) stepped through `Simulation.frames()` - tension law, stability check, span ends, support
pulls - with frames only at the start and the end, timed by `RunStats.solver_wall_s` (frame building
excluded). Updates = steps x rows x points per row (upwind: nodes, cells + 1; ADER: cells; modal:
modes = cells). The numba kernels are compiled (or loaded from the cache) by a warm-up run first,
and the first-call compile time with an empty cache is measured separately (`--compile`).
Prints a markdown table. Takes ~2 minutes at the default budget.

`--ader3`: ader3 with the general ADER kernels (`ader_nb`, `Ader.fast` False) and with the fast
linear-map kernels (`ader3_nb`, the default) side by side, interleaved, median of `--repeats` runs at each
size, then the issue's line: 100 spans x 100 cells, 60 s simulated at cfl 0.9 (as bench/cases_bench.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solver import Simulation, load_scenario  # noqa: E402
from solver.schemes import ader  # noqa: E402

SIZES = ((2, 100), (2, 1000), (100, 100))
SCHEMES = ("upwind", "ader2", "ader3", "ader3-eno", "ader4", "ader5", "modal")


def scenario(spans: int, cells: int, scheme: str, steps: int | None = None):
    sc = load_scenario("thesis-8m")
    sc = dataclasses.replace(sc, line=dataclasses.replace(sc.line, n_spans=spans), initial=(sc.initial[0],) * spans)
    sc = sc.with_overrides(scheme=scheme, cells_per_span=cells, cfl=0.9 if scheme != "upwind" else None)
    if scheme == "upwind":
        sc = sc.with_overrides(dt_star=0.5 * (1.0 / cells))  # c dt/ds ~ 0.5 c, stable like the thesis's 0.1 at 100
    if steps is not None:
        sim = Simulation(sc)
        sc = sc.with_overrides(t_end_star=steps * sim.dt_star, every_steps=steps)
    return sc


def simulation(sc, fast: bool = True) -> Simulation:
    """The run of sc; fast False: an ADER scheme with the general compiled kernel (`Ader.fast`)."""
    sim = Simulation(sc)
    if hasattr(sim.scheme, "fast"):
        sim.scheme.fast = sim.scheme.fast and fast
    return sim


def rate(spans: int, cells: int, scheme: str, kernels: str, budget: float, fast: bool = True) -> tuple[float, int]:
    os.environ["GALLOP_KERNELS"] = kernels
    steps = 8
    while True:
        sim = simulation(scenario(spans, cells, scheme, steps), fast)
        for _ in sim.frames():
            pass
        wall = sim.stats.solver_wall_s
        if wall >= budget or steps >= 2_000_000:
            break
        steps = min(2_000_000, max(2 * steps, int(steps * 1.2 * budget / max(wall, 1e-6))))
    points = sim.scheme.v.size if hasattr(sim.scheme, "v") else sim.scheme.z.size
    return sim.n_steps * points / wall, sim.n_steps


COMPILE_PROBE = """
import os, time
t0 = time.perf_counter()
from solver import Simulation, load_scenario
t1 = time.perf_counter()
for s in {schemes!r}:
    sim = Simulation(load_scenario("thesis-8m").with_overrides(scheme=s, cells_per_span=20, t_end_s=0.05))
    list(sim.frames())
print(f"{{t1 - t0:.3f}} {{time.perf_counter() - t1:.3f}}")
"""


def compile_times(schemes: list[str]) -> tuple[float, float, float]:
    """(import s, first run with an empty cache s, same with the cache filled) in fresh processes."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp, GALLOP_KERNELS="numba")
        code = COMPILE_PROBE.format(schemes=schemes)
        runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
                for _ in range(2)]  # fmt: skip
    (imp, cold), (_, warm) = (map(float, r.stdout.split()) for r in runs)
    env = dict(os.environ, GALLOP_KERNELS="numpy")
    r = subprocess.run([sys.executable, "-c", COMPILE_PROBE.format(schemes=schemes)], env=env, capture_output=True,
                       text=True, check=True)  # fmt: skip
    return imp, cold, warm, float(r.stdout.split()[1])


def long_line(spans: int = 100, cells: int = 100, t_end_s: float = 60.0):
    sc = load_scenario("thesis-8m")
    sc = dataclasses.replace(sc, line=dataclasses.replace(sc.line, n_spans=spans), initial=(sc.initial[0],) * spans)
    return sc.with_overrides(scheme="ader3", cells_per_span=cells, cfl=0.9, t_end_s=t_end_s, every_steps=10**9)


def ader3_fast(sizes, budget: float, repeats: int) -> None:
    """ader3: general numba kernels against ader3_nb, interleaved, medians."""
    os.environ["GALLOP_KERNELS"] = "numba"
    for fast in (False, True):  # warm-up
        list(simulation(scenario(2, 20, "ader3", 4), fast).frames())
    print("| ader3, spans x cells | general numba [cell-updates/s] | ader3_nb [cell-updates/s] | speed-up |")
    print("|---|---|---|---|")
    for spans, cells in sizes:
        runs = {False: [], True: []}
        for _ in range(repeats):
            for fast in (False, True):
                runs[fast].append(rate(spans, cells, "ader3", "numba", budget, fast)[0])
        old, new = (float(np.median(runs[k])) for k in (False, True))
        print(f"| {spans}x{cells} | {old:.3g} | {new:.3g} | {new / old:.1f}x |", flush=True)
    walls = {False: [], True: []}
    for _ in range(repeats):
        for fast in (False, True):
            sim = simulation(long_line(), fast)
            for _ in sim.frames():
                pass
            walls[fast].append(sim.stats.solver_wall_s)
    cells = sim.scheme.v.size
    for fast in (False, True):
        c = float(np.median(walls[fast]))
        label = "ader3_nb" if fast else "general numba"
        print(f"\n100 spans x 100 cells, 60 s simulated, ader3 cfl 0.9, {label}: {sim.n_steps} steps, compute "
              f"{c:.3f} s (median of {repeats}), {sim.n_steps * cells / c:.3g} cell-updates/s, "
              f"real-time factor {60.0 / c:.0f}x")  # fmt: skip


def ader_all(sizes, budget: float, repeats: int) -> None:
    """Every ADER scheme: general numba kernels (`Ader.fast` False) against the fast linear-map ones
    (`ader3_nb` for ader3, `ader_lin_nb` for the other fixed stencils; ENO has no fast kernel), interleaved,
    medians."""
    os.environ["GALLOP_KERNELS"] = "numba"
    names = [name for name, _, _ in ader.SCHEMES]
    for s in names:  # warm-up: compile or load every kernel
        for fast in (False, True):
            list(simulation(scenario(2, 20, s, 4), fast).frames())
    print("| scheme | spans x cells | general numba [cell-updates/s] | fast [cell-updates/s] | speed-up |")
    print("|---|---|---|---|---|")
    for s in names:
        for spans, cells in sizes:
            runs = {False: [], True: []}
            for _ in range(repeats):
                for fast in (False, True):
                    runs[fast].append(rate(spans, cells, s, "numba", budget, fast)[0])
            old, new = (float(np.median(runs[k])) for k in (False, True))
            print(f"| {s} | {spans}x{cells} | {old:.3g} | {new:.3g} | {new / old:.1f}x |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=0.4, help="seconds of compute per measurement")
    ap.add_argument("--schemes", default=",".join(SCHEMES))
    ap.add_argument("--sizes", default=",".join(f"{a}x{b}" for a, b in SIZES))
    ap.add_argument("--compile", action="store_true", help="also measure compile and cached start-up times")
    ap.add_argument("--ader3", action="store_true", help="only ader3: general numba kernels vs ader3_nb, and the line")
    ap.add_argument("--ader-all", action="store_true", help="every ADER scheme: general numba vs fast kernels")
    ap.add_argument("--repeats", type=int, default=3, help="--ader3, --ader-all: runs per measurement (median)")
    a = ap.parse_args()
    schemes = a.schemes.split(",")
    sizes = [tuple(int(x) for x in s.split("x")) for s in a.sizes.split(",")]
    if a.ader3:
        ader3_fast(sizes, a.budget, a.repeats)
        return
    if a.ader_all:
        ader_all(sizes, a.budget, a.repeats)
        return
    if a.compile:
        imp, cold, warm, np_run = compile_times(schemes)
        print(f"import solver {imp:.2f} s; first run of {len(schemes)} schemes with an empty numba cache {cold:.2f} s, "
              f"with the cache filled {warm:.2f} s (numpy kernels: {np_run:.2f} s)\n")  # fmt: skip
    os.environ["GALLOP_KERNELS"] = "numba"
    for s in schemes:  # warm-up: compile or load every kernel
        list(Simulation(scenario(2, 20, s, 4)).frames())
    head = "| scheme | spans x cells | numpy [updates/s] | numba [updates/s] | speed-up |"
    print(head + "\n|---|---|---|---|---|")
    for s in schemes:
        for spans, cells in sizes:
            t0 = time.perf_counter()
            r_np, _ = rate(spans, cells, s, "numpy", a.budget)
            r_nb, _ = rate(spans, cells, s, "numba", a.budget)
            print(f"| {s} | {spans}x{cells} | {r_np:.3g} | {r_nb:.3g} | {r_nb / r_np:.0f}x |", flush=True)
            if time.perf_counter() - t0 > 30:
                print(f"<!-- {s} {spans}x{cells} took {time.perf_counter() - t0:.0f} s -->")


if __name__ == "__main__":
    main()
