"""What the Rerun file sink (`gallop run --rrd`) costs a run, against its budget of 25 us a frame
plus 20 ms a run, until the .rrd is complete.

    python bench/rerun_sink_bench.py [--repeat 5] [--cases thesis-8m,thesis-60s,gallop-1h]
    GALLOP_ROOT=/work/ref python bench/rerun_sink_bench.py     # the same on another checkout

Cases: thesis-8m as shipped (1001 frames), the thesis line for 60 s (2443 frames) and the 3-D
galloping case for 1 hour (gallop-thesis-10ms, t_end 3600 s: 36001 frames). Per case, interleaved
runs in one process after one warm-up of each kind, medians of --repeat: the bare run (frames, no
sink) and the run with the sink, each through `run_to_sinks` (frames) and, where the checkout has
them, `run_batches_to_sinks` (Simulation.batches()). The clock stops when every sink's `wait` has
returned and the file is complete (RerunSink disconnects at `end`; the old worker process of
GALLOP_ROOT=/work/ref closes it beside the run, which `wait` waits for). Wall and process CPU (all
threads: Rerun encodes and writes on its own; the old worker's CPU is its own process's, not counted)
and the CPU of the solver's thread over bare, per frame and against the budget. On a shared machine
the wall is the figure others' load inflates (the bare run's own wall is then up to ~2x its CPU).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.environ.get("GALLOP_ROOT", str(Path(__file__).resolve().parents[1])))

import rerun as rr  # noqa: E402

from solver import Simulation, load_scenario  # noqa: E402

try:  # this checkout's layout
    from gallop_viz.rerun.sink import RerunSink
    from gallop_viz.sinks.base import run_to_sinks

    try:
        from gallop_viz.sinks.base import run_batches_to_sinks
    except ImportError:
        run_batches_to_sinks = None
    worker = None
except ImportError:  # the layout before the redesign (ae98ed6): the sink of --rrd is the worker's
    from gallop_viz.rerun_sink import RerunSink

    from gallop_viz import rerun_proc as worker
    from gallop_viz.sinks import run_to_sinks

    run_batches_to_sinks = None

CASES = {
    "thesis-8m": ("thesis-8m", None),
    "thesis-60s": ("thesis-8m", 60.0),
    "gallop-1h": ("gallop-thesis-10ms", 3600.0),
}
BUDGET_US, BUDGET_RUN_MS = 25.0, 20.0


def sinks_of(kind: str, path: Path) -> list:
    if kind.startswith("bare"):
        return []
    if worker is not None:
        return [worker.RerunProcessSink(rrd=path)]
    rec = rr.RecordingStream("gallop-bench", recording_id=f"bench-{time.time_ns()}")
    rec.set_sinks(rr.FileSink(str(path)))
    return [RerunSink(rec)]


def one(sc, kind: str, path: Path) -> tuple[float, float, float, int]:
    """(wall, process CPU, this thread's CPU [s], frames) of one run, until the file is complete."""
    path.unlink(missing_ok=True)
    sim = Simulation(sc)
    sinks = sinks_of(kind, path)
    c0, m0, t0 = time.process_time(), time.thread_time(), time.perf_counter()
    if kind.endswith("batches"):
        n = sum(len(b) for b in run_batches_to_sinks(sim.info(), sim.batches(), sinks, sim.stats))
    else:
        n = sum(1 for _ in run_to_sinks(sim.info(), sim.frames(), sinks, sim.stats))
    for s in sinks:
        s.wait()
    wall, cpu, main = time.perf_counter() - t0, time.process_time() - c0, time.thread_time() - m0
    if sinks and not path.stat().st_size:
        raise SystemExit(f"{kind}: empty .rrd")
    return wall, cpu, main, n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cases", default=",".join(CASES))
    a = ap.parse_args()
    kinds = ["bare", "rerun"] + (["bare-batches", "rerun-batches"] if run_batches_to_sinks else [])
    if worker is not None:
        worker.start_worker()
    print(f"checkout {os.environ.get('GALLOP_ROOT', 'this one')}, rerun-sdk {rr.__version__}, {a.repeat} repeats\n")
    head = "case | frames | path | bare [ms] | wall over bare [ms] | us/frame | budget [ms] | within"
    print(f"| {head} | CPU over bare: process, solver's thread [ms] | .rrd [MB] |\n" + "|---" * 10 + "|")
    for case in a.cases.split(","):
        name, t_end = CASES[case]
        sc = load_scenario(name) if t_end is None else load_scenario(name).with_overrides(t_end_s=t_end)
        runs: dict[str, list[tuple[float, float, float, int]]] = {k: [] for k in kinds}
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "run.rrd"
            for k in kinds:
                one(sc, k, path)  # warm-up: kernels, imports, the worker's first run
            for _ in range(a.repeat):
                for k in kinds:
                    runs[k].append(one(sc, k, path))
            size = path.stat().st_size / 1e6
        for path_kind in ("", "-batches")[: len(kinds) // 2]:
            bare, sink = runs["bare" + path_kind], runs["rerun" + path_kind]
            n = bare[0][3]

            def over(j: int, bare=bare, sink=sink) -> float:
                return (statistics.median(r[j] for r in sink) - statistics.median(r[j] for r in bare)) * 1e3

            bw, wall = statistics.median(r[0] for r in bare) * 1e3, over(0)
            budget = BUDGET_US * n * 1e-3 + BUDGET_RUN_MS
            label = "batches" if path_kind else "frames"
            row = f"| {case} | {n} | {label} | {bw:.0f} | {wall:.1f} | {wall / n * 1e3:.1f} | {budget:.0f} "
            print(row + f"| {'yes' if wall <= budget else 'NO'} | {over(1):.1f}, {over(2):.1f} | {size:.1f} |")


if __name__ == "__main__":
    main()
