"""Overhead of each sink at its default cadence, as a ratio to the bare solver in the same run.

    python bench/sinks_bench.py [--scenario thesis-8m] [--repeat 3] [--t-end SECONDS]

Each the median of --repeat interleaved runs, in one process: the bare solver (frames built at the
scenario's cadence, no sink), CsvSink, the Rerun file sink (RerunSink on an rr.FileSink, every frame)
and McapSink (geometry at every frame) - the defaults of `gallop run --csv / --rrd / --mcap` - then
McapSink with geometry at every 10th frame (`--mcap-geometry-every 10`, the goldens' cadence), McapSink
with zstd chunks (smaller files; the default is uncompressed) and all three default sinks at once.
Also the solver's compute alone (`RunStats.solver_wall_s`: without
the frames, but for forced ader3, whose frames are built in the compiled call with the steps:
solver/block_loop.py), the rest of the bare run (bare wall - compute: the frames and the loop), each
sink's cost per frame and the size of the files it wrote.
Ratio = (wall with sink) / (bare wall), of the medians and of the fastest runs (the least disturbed by
other work on a shared machine); the wall ends when `run_to_sinks` returns, and the column "until the
files are complete" when every sink's `wait` has (the sinks here complete their files in `end`).
Takes ~30 s for thesis-8m.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rerun as rr  # noqa: E402

from gallop_viz.recording.sink import McapSink  # noqa: E402
from gallop_viz.rerun.sink import RerunSink  # noqa: E402
from gallop_viz.sinks.base import CsvSink, run_to_sinks  # noqa: E402
from solver import Simulation, load_scenario  # noqa: E402


def make(kind: str, tmp: Path, sc) -> list:
    if kind == "csv":
        return [CsvSink(tmp / "run.csv")]
    if kind == "rerun":  # what `gallop run --rrd` does
        rec = rr.RecordingStream("gallop-bench", recording_id=f"bench-{time.time_ns()}")
        rec.set_sinks(rr.FileSink(str(tmp / "run.rrd")))
        return [RerunSink(rec, every=1)]
    if kind == "mcap":
        return [McapSink(tmp / "run.mcap", scenario=sc)]
    if kind == "mcap-none":
        return [McapSink(tmp / "run.mcap", scenario=sc, compression=None)]
    if kind == "mcap-zstd":
        return [McapSink(tmp / "run.mcap", scenario=sc, compression="zstd")]
    if kind == "mcap-geo10":
        return [McapSink(tmp / "run.mcap", scenario=sc, geometry_every=10)]
    if kind == "all":
        return make("csv", tmp, sc) + make("rerun", tmp, sc) + make("mcap", tmp, sc)
    return []


def timed(sc, kind: str, tmp: Path) -> tuple[float, float, float, int, int]:
    """(the run's wall, the wall until every file is complete, the solver's compute, frames, bytes):
    the run ends when `run_to_sinks` returns, the files are complete once every sink's `wait` has."""
    for old in tmp.iterdir():
        old.unlink()
    sim = Simulation(sc)
    sinks = make(kind, tmp, sc)
    t0 = time.perf_counter()
    n = sum(1 for _ in run_to_sinks(sim.info(), sim.frames(), sinks, sim.stats))
    wall = time.perf_counter() - t0
    for s in sinks:
        s.wait()
    closed = time.perf_counter() - t0
    return wall, closed, sim.stats.solver_wall_s, n, sum(p.stat().st_size for p in tmp.iterdir())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis-8m")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    a = ap.parse_args()
    sc = load_scenario(a.scenario)
    if a.t_end is not None:  # a longer run: the sinks' start and end costs weigh less
        sc = sc.with_overrides(t_end_s=a.t_end)
    kinds = ("bare", "csv", "mcap", "mcap-none", "mcap-zstd", "mcap-geo10", "rerun", "all")
    walls: dict[str, list[float]] = {k: [] for k in kinds}
    closed: dict[str, list[float]] = {k: [] for k in kinds}
    sizes: dict[str, int] = {}
    compute: list[float] = []
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for k in kinds:  # warm-up: kernels, imports, the sinks' first run in a process
            timed(sc, k, tmp)
        for _ in range(a.repeat):
            for k in kinds:  # interleaved, so drifts of the shared machine hit every sink alike
                w, wc, c, n, sizes[k] = timed(sc, k, tmp)
                walls[k].append(w)
                closed[k].append(wc)
                if k == "bare":
                    compute.append(c)
    bare, bare_min = statistics.median(walls["bare"]), min(walls["bare"])
    sim = Simulation(sc)
    print(f"{a.scenario}: {n} frames, {sim.n_steps} steps, {sim.scheme.name} ({sim.scheme.kernels} kernels)")
    solver = statistics.median(compute)
    print(f"solver compute of the bare run (RunStats.solver_wall_s): {solver * 1e3:.1f} ms")
    rest = bare - solver
    print(f"the rest of the bare run (frames, the loop): {rest * 1e3:.1f} ms ({rest / n * 1e6:.0f} us per frame)\n")
    print(
        "| run | wall [ms], median | ratio to bare (medians) | ratio to bare (fastest runs) "
        "| per frame over bare [us] | until the files are complete: ratio (medians, fastest) | files [MB] |"
        "\n|---|---|---|---|---|---|---|"
    )
    for k in kinds:
        m, lo = statistics.median(walls[k]), min(walls[k])
        mc, loc = statistics.median(closed[k]), min(closed[k])
        row = f"| {k} | {m * 1e3:.0f} | {m / bare:.2f} | {lo / bare_min:.2f} | {(m - bare) / n * 1e6:.0f} "
        print(row + f"| {mc / bare:.2f}, {loc / bare_min:.2f} | {sizes[k] / 1e6:.2f} |")


if __name__ == "__main__":
    main()
