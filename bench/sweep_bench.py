"""Sweep throughput: the issue-7 target "a 1,000-case wind sweep of the thesis line (60 s simulated
each) in <= 1 minute on a 2-core machine", measured with `gallop sweep`'s own machinery.

    python bench/sweep_bench.py                    # 1,000 cases (long with the numpy solver)
    python bench/sweep_bench.py --cases 40         # a sample; the 1,000-case time is projected
    python bench/sweep_bench.py --cells 20 --workers 2 --every-s 0.2
    python bench/sweep_bench.py --resolution       # a case at 20, 40, 80 cells against 160

Runs a wind-speed grid (2..20 m/s) of `gallop-thesis-10ms` for --t-end seconds each on --workers
local processes into a temporary folder and reports: cases per second and the projected time of
1,000 cases; per case the cells, steps and frames, the solver's time (stepping only) and the
framework's overhead split into (a) inside the case: parse, statics, frames, galloping measures
(case wall - solver time) and (b) outside: pool start, dispatch, journal files (workers x sweep wall -
sum of case walls), and the time to write the tables and the plot. Not part of the test suite.

--resolution runs one case (`run_case`) per wind speed at 20, 40, 80 and 160 cells per span and prints
the amplitude, peak tension and onset against 160 cells.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gallop_viz.sweep.run import default_workers, run_sweep  # noqa: E402
from gallop_viz.sweep.spec import parse_spec  # noqa: E402
from gallop_viz.sweep.tables import write_outputs  # noqa: E402


def spec_dict(args: argparse.Namespace, out: Path) -> dict:
    overrides: dict = {"run.t_end_s": args.t_end}
    if args.cells:
        overrides["numerics.cells_per_span"] = args.cells
    if args.scheme:
        overrides["numerics.scheme"] = args.scheme
    if args.every_s:
        overrides["run.every_s"] = args.every_s
    return {
        "base": "gallop-thesis-10ms",
        "output": str(out),
        "overrides": overrides,
        "grid": {"wind.speed_m_s": {"linspace": [2.0, 20.0, args.cases]}},
    }


def resolution_study(args: argparse.Namespace) -> int:
    """A sweep case at 20, 40, 80 cells against 160: amplitude, peak tension, onset."""
    import copy
    import tomllib

    from gallop_viz.sweep.run import run_case

    doc = tomllib.loads(
        (Path(__file__).resolve().parents[1] / "solver/scenario/shipped/gallop-thesis-10ms.toml").read_text()
    )
    print(f"resolution   gallop-thesis-10ms, {args.t_end:g} s, {args.scheme or 'ader3'}; differences against 160 cells")
    for U in (4.0, 7.0, 10.0, 14.0, 20.0):
        rows = {}
        for cells in (20, 40, 80, 160):
            d = copy.deepcopy(doc)
            d["run"]["t_end_s"], d["wind"]["speed_m_s"] = args.t_end, U
            d["numerics"]["cells_per_span"], d["numerics"]["scheme"] = cells, args.scheme or "ader3"
            rows[cells] = run_case(d, f"U{U:g}-c{cells}")
            assert rows[cells]["status"] == "ok", rows[cells]["error"]
        ref = rows[160]
        for cells, r in rows.items():
            amp = 100 * (r["max_amplitude_m"] / ref["max_amplitude_m"] - 1)
            peak = 100 * (r["peak_tension_N"] / ref["peak_tension_N"] - 1)
            onset = "-" if r["onset_s"] is None or ref["onset_s"] is None else f"{r['onset_s'] - ref['onset_s']:+.2f} s"
            print(
                f"  U {U:4.1f} m/s {cells:3d} cells: amplitude {r['max_amplitude_m']:.3f} m ({amp:+.2f} %), "
                f"peak tension {r['peak_tension_N']:.0f} N ({peak:+.2f} %), onset {r['onset_s'] or 0:.2f} s ({onset}); "
                f"solver {r['solver_s'] * 1e3:.0f} ms, case {r['wall_s'] * 1e3:.0f} ms"
            )
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--t-end", type=float, default=60.0, help="simulated seconds per case")
    ap.add_argument("--cells", type=int, help="cells per span (default: the scenario's, 40)")
    ap.add_argument("--scheme", help="scheme (default: the scenario's, ader3)")
    ap.add_argument("--every-s", type=float, help="frame cadence [s] (default: the scenario's, 0.1 s)")
    ap.add_argument("--workers", type=int, default=default_workers())
    ap.add_argument("--resolution", action="store_true", help="a case at 20, 40, 80 cells per span against 160")
    args = ap.parse_args()
    if args.resolution:
        return resolution_study(args)

    with tempfile.TemporaryDirectory() as tmp:
        spec = parse_spec(spec_dict(args, Path(tmp) / "out"), Path(tmp), "bench")
        t0 = time.perf_counter()
        res = run_sweep(spec, workers=args.workers, plot=False)
        wall = time.perf_counter() - t0
        t1 = time.perf_counter()
        write_outputs(spec, res, plot=True)
        outputs_s = time.perf_counter() - t1
    rows = [res.rows[c.case_id] for c in res.cases]
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        print("no case ran:", rows[0]["error"])
        return 1
    case_wall = sum(r["wall_s"] for r in rows)
    solver = sum(r.get("solver_s", 0.0) for r in ok)
    cells = ok[0]["cells_per_span"]
    steps = statistics.mean(r["n_steps"] for r in ok)
    frames = statistics.mean(r["frames"] for r in ok)
    rate = len(rows) / wall
    print(
        f"machine      {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}"
    )
    print(
        f"sweep        {len(rows)} cases of gallop-thesis-10ms ({len(ok)} ok), {args.t_end:g} s simulated each, "
        f"{args.workers} workers"
    )
    print(f"numerics     {cells} cells/span x 2 spans, {steps:.0f} steps and {frames:.0f} frames per case (mean)")
    print(f"wall         {wall:.2f} s = {rate:.3f} cases/s; 1,000 cases projected {1000 / rate:.0f} s (target <= 60 s)")
    print(
        f"per case     {case_wall / len(rows) * 1e3:.1f} ms wall, "
        f"of which solver steps {solver / len(ok) * 1e3:.1f} ms "
        f"({solver / len(ok) / steps * 1e6:.1f} us/step = {2 * cells * steps * len(ok) / solver:.3g} cell-updates/s)"
    )
    inside = (case_wall - solver) / len(rows)
    outside = (args.workers * wall - case_wall) / len(rows)
    print(
        f"overhead     in the case {inside * 1e3:.1f} ms ({100 * inside / (case_wall / len(rows)):.1f} % of its wall: "
        f"parse, statics, frames, measures); outside {outside * 1e3:.1f} ms/case (pool start, dispatch, journal, idle)"
    )
    print(f"tables+png   {outputs_s:.2f} s for {len(rows)} rows")
    print(f"kernels      {os.environ.get('GALLOP_KERNELS', 'numba (default)')}")
    steady = 1000 * case_wall / len(rows) / args.workers
    print(
        f"steady       1,000 cases projected from the case walls alone {steady:.0f} s "
        f"(no pool start, dispatch or idle: the limit as the sample grows)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
