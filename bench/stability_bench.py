"""Linear stability throughput (issue 21, item 5): "one case in at most 10 ms after start-up, a 10,000-case stability
sweep in at most 30 s on 2 cores", measured as whole processes (start-up included).

    python bench/stability_bench.py                   # one case and the 10,000-case sweep
    python bench/stability_bench.py --cases 2000      # a smaller sweep (its time is also projected to 10,000)
    python bench/stability_bench.py --no-sweep

One case: `gallop stability SCENARIO` as a whole process (wall, start-up included), and inside one process after
start-up (imports, the first call) the median of --repeat calls of parse + `line_stability` (every mode named, as
the command prints them) and of the sweep's case (`stability_case`: the least stable mode named) on the thesis-like
two-span line (`gallop-thesis-10ms`) and the shipped twisting bundles. Sweep: `gallop sweep SPEC --stability
--workers 2` over wind speed x angle of attack of `gallop-thesis-10ms` (100 x 100 = 10,000 cases) into a temporary
folder: the process's wall time, its CPU time and its children's (the workers), and the load average before and
after (the machine is shared: other processes' load slows the wall time, not the CPU time).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GALLOP = [sys.executable, "-m", "gallop_viz.cli.main"]
CASES = ("gallop-thesis-10ms", "bundle-coupled", "bundle-coupled-pendulums")

IN_PROCESS = """
import statistics, sys, time, tomllib
from importlib import resources
from gallop_viz.sweep.run import stability_case
from solver.model.stability import line_stability
from solver.scenario import parse_scenario
name, repeat = sys.argv[1], int(sys.argv[2])
data = tomllib.loads((resources.files("solver.scenario") / "shipped" / f"{name}.toml").read_text())
line_stability(parse_scenario(data, name)); stability_case(data, name)  # start-up: imports, first call
full, case = [], []
for _ in range(repeat):
    t0 = time.perf_counter(); line_stability(parse_scenario(data, name)); t1 = time.perf_counter()
    stability_case(data, name); t2 = time.perf_counter()
    full.append(t1 - t0); case.append(t2 - t1)
print(1e3 * statistics.median(full), 1e3 * statistics.median(case), 1e3 * min(full), 1e3 * min(case))
"""


def one_case(repeat: int) -> None:
    for name in CASES:
        t0 = time.perf_counter()
        done = subprocess.run([*GALLOP, "stability", name], cwd=ROOT, capture_output=True, text=True)
        whole = time.perf_counter() - t0
        if done.returncode != 0:
            print(f"one case     {name}: failed: {done.stderr.strip()}")
            continue
        verdict = next(line for line in done.stdout.splitlines() if line.startswith(("stable", "UNSTABLE")))
        env = os.environ | {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}  # as `gallop stability` sets them
        got = subprocess.run([sys.executable, "-c", IN_PROCESS, name, str(repeat)], cwd=ROOT, capture_output=True,
                             text=True, check=True, env=env).stdout.split()  # fmt: skip
        full, case, full_min, case_min = (float(x) for x in got)
        print(f"one case     {name}: whole process {1e3 * whole:.0f} ms; after start-up (median of {repeat}) "
              f"{full:.2f} ms with every mode named (min {full_min:.2f}), {case:.2f} ms as a sweep case "
              f"(min {case_min:.2f})")  # fmt: skip
        print(f"             {verdict}")


def sweep(n: int, workers: int) -> None:
    a = max(1, round(n**0.5))
    b = max(1, n // a)
    with tempfile.TemporaryDirectory(prefix="stability-bench-") as tmp:
        spec = Path(tmp) / "spec.toml"
        spec.write_text(
            f'base = "gallop-thesis-10ms"\noutput = "{Path(tmp) / "out"}"\n[grid]\n'
            f'"wind.speed_m_s" = {{ linspace = [1.0, 20.0, {a}] }}\n'
            f'"wind.alpha0_deg" = {{ linspace = [0.0, 60.0, {b}] }}\n'
        )
        load0 = os.getloadavg()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run([*GALLOP, "sweep", str(spec), "--stability", "--workers", str(workers), "--no-progress",
                               "--yes"], cwd=ROOT, capture_output=True, text=True)  # fmt: skip
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        load1 = os.getloadavg()
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        line = next((x for x in done.stdout.splitlines() if x.startswith("cases")), done.stderr.strip())
        print(f"sweep        {a * b:,} stability cases on {workers} workers: {wall:.1f} s whole process "
              f"({wall * 10_000 / (a * b):.1f} s per 10,000), CPU {cpu:.1f} s in all ({1e3 * cpu / (a * b):.2f} ms a "
              f"case); load average {load0[0]:.2f} before, {load1[0]:.2f} after")  # fmt: skip
        print(f"             {line}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=10_000, help="stability sweep cases (default 10,000)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repeat", type=int, default=50, help="calls per one-case median")
    p.add_argument("--no-sweep", action="store_true")
    args = p.parse_args()
    print(f"machine      {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")  # fmt: skip
    one_case(args.repeat)
    if not args.no_sweep:
        sweep(args.cases, args.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
