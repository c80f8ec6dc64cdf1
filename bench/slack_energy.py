"""Energy made at slack snaps (issue 19): for each slack start of the thesis line and every registered
scheme, the largest rise of the model's energy E above E0 at any frame of a free run, as a share of the
motion's energy E0 - E_static, and whether the run blew up.

    python bench/slack_energy.py                 # default settings: 100 cells a span, CFL 0.9, t* = 10
    python bench/slack_energy.py --cells 50 200  # other grids
    python bench/slack_energy.py --cfl 0.5 --schemes upwind ader3

The goal: no scheme above 1 % at the default settings, and no blow-up; "refused": the scheme is not offered
for a cable released slack (`CableScheme.slack_start`).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from solver import Simulation, load_scenario
from solver.errors import GallopError, InputError
from solver.scenario.schema import InitialShape
from solver.schemes import names


def cases() -> dict[str, object]:
    """The slack starts of the issue: name -> Scenario (t* = 10, no wind, no damping)."""
    base = load_scenario("thesis-8m")

    def release(sc, **shape):
        return dataclasses.replace(sc, initial=tuple(InitialShape(**shape) for _ in sc.initial))

    def line(sc, **kw):
        return dataclasses.replace(sc, line=dataclasses.replace(sc.line, **kw))

    return {
        "straight chord": release(base, kind="factor", value=0.0),
        "above supports": release(base, kind="factor", value=-0.5),
        "thesis-6m": load_scenario("thesis-6m"),
        "thesis-15m": load_scenario("thesis-15m"),
        "EA x 10, 0.9": release(line(base, EA=10 * base.line.EA), kind="factor", value=0.9),
        "sag 20 m, 0.9": release(line(base, sag=20.0), kind="factor", value=0.9),
        "sag 40 m, 0.9": release(line(base, sag=40.0), kind="factor", value=0.9),
    }


def measure(sc, scheme: str, cells: int, cfl: float) -> tuple[float, str, float]:
    """(max (E - E0) / (E0 - E_static), '' or the error, wall s)."""
    sc = sc.with_overrides(scheme=scheme, cells_per_span=cells, cfl=cfl, t_end_star=10.0, every_steps=1)
    t0 = time.perf_counter()
    try:
        sim = Simulation(sc)
        e = np.concatenate([b.energy_J for b in sim.batches()])
    except InputError:
        return float("nan"), "refused", time.perf_counter() - t0
    except GallopError as exc:
        return float("nan"), str(exc).split(":")[0][:40], time.perf_counter() - t0
    motion = e[0] - sim.info().static_energy_J
    return float((e.max() - e[0]) / motion), "", time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs="+", default=[100])
    ap.add_argument("--cfl", type=float, default=0.9)
    ap.add_argument("--schemes", nargs="+", default=names())
    ap.add_argument("--cases", nargs="+", default=None)
    a = ap.parse_args()
    table = cases()
    chosen = a.cases or list(table)
    print(f"max (E - E0) / (E0 - E_static) in %, CFL {a.cfl}, t* = 10")
    print(f"{'scheme':<11}{'cells':>6}  " + "".join(f"{c[:14]:>15}" for c in chosen))
    for scheme in a.schemes:
        for cells in a.cells:
            row = []
            for c in chosen:
                rise, err, _ = measure(table[c], scheme, cells, a.cfl)
                text = f"{100 * rise:.2f}" if not err else ("refused" if err == "refused" else "BLOW-UP")
                row.append(f"{text:>15}")
            print(f"{scheme:<11}{cells:>6}  " + "".join(row), flush=True)


if __name__ == "__main__":
    main()
