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
import time

from solver.errors import GallopError, InputError
from solver.run.slack_study import cases, energy_rise
from solver.schemes import names


def measure(sc, scheme: str, cells: int, cfl: float) -> tuple[float, str, float]:
    """(max (E - E0) / (E0 - E_static), '' or the error ("refused": not offered for slack starts), wall s)."""
    t0 = time.perf_counter()
    try:
        rise, _ = energy_rise(sc, scheme, cells, cfl)
    except InputError:
        return float("nan"), "refused", time.perf_counter() - t0
    except GallopError as exc:
        return float("nan"), str(exc).split(":")[0][:40], time.perf_counter() - t0
    return rise, "", time.perf_counter() - t0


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
