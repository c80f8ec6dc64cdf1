"""Where the Rerun file sink's overhead goes: the whole run against the bare solver, and its phases.

    python bench/rerun_sink_bench.py [--scenario thesis-8m] [--repeat 9] [--batch 256]

Interleaved runs in one process (bare solver, then RerunSink on an rr.FileSink), medians of
--repeat after one warm-up. Per phase: wall time and the main thread's CPU time of `begin` (of
which `send_blueprint`), the batches (`flush`, the last one inside `end`) and `end` (of which
`disconnect`, which waits for Rerun's threads to encode and write what is left). Wall above CPU in a
phase is time the solver's thread waited (on Rerun's threads, or on the GIL they took).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rerun as rr  # noqa: E402

from gallop_viz.rerun.sink import RerunSink  # noqa: E402
from gallop_viz.sinks.base import run_to_sinks  # noqa: E402
from solver import Simulation, load_scenario  # noqa: E402


def timed(obj, name: str, acc: dict[str, float]) -> None:
    """Wrap obj.name to add its wall and thread CPU time to acc."""
    f = getattr(obj, name)

    def g(*a, **k):
        c0, t0 = time.thread_time(), time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            acc[f"{name} wall"] += time.perf_counter() - t0
            acc[f"{name} cpu"] += time.thread_time() - c0

    setattr(obj, name, g)


def one(sc, tmp: Path, batch: int | None) -> tuple[float, dict[str, float], int]:
    sim, acc, sinks = Simulation(sc), defaultdict(float), []
    if batch is not None:
        rec = rr.RecordingStream("gallop-bench", recording_id=f"bench-{time.time_ns()}")
        rec.set_sinks(rr.FileSink(str(tmp / "run.rrd")))
        sink = RerunSink(rec, batch=batch)
        for name in ("begin", "flush", "end"):
            timed(sink, name, acc)
        for name in ("send_blueprint", "disconnect"):
            timed(rec, name, acc)
        sinks = [sink]
    t0 = time.perf_counter()
    n = sum(1 for _ in run_to_sinks(sim.info(), sim.frames(), sinks, sim.stats))
    return time.perf_counter() - t0, acc, n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis-8m")
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--batch", type=int, default=256)
    a = ap.parse_args()
    sc = load_scenario(a.scenario)
    walls: dict[str, list[float]] = {"bare": [], "rerun": []}
    phases: dict[str, list[float]] = defaultdict(list)
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        one(sc, tmp, a.batch)  # warm-up (kernels, imports, caches)
        for _ in range(a.repeat):
            walls["bare"].append(one(sc, tmp, None)[0])
            wall, acc, n = one(sc, tmp, a.batch)
            walls["rerun"].append(wall)
            for k, v in acc.items():
                phases[k].append(v)
    bare, rerun = statistics.median(walls["bare"]), statistics.median(walls["rerun"])
    print(f"{a.scenario}: {n} frames, batch {a.batch}; bare {bare * 1e3:.1f} ms, with the Rerun file sink")
    print(f"{rerun * 1e3:.1f} ms: ratio {rerun / bare:.3f}, {(rerun - bare) / n * 1e6:.1f} us per frame over bare\n")
    print("| phase | wall [ms] | main-thread CPU [ms] |\n|---|---|---|")
    for name in ("begin", "send_blueprint", "flush", "end", "disconnect"):
        if f"{name} wall" in phases:
            w, c = statistics.median(phases[f"{name} wall"]), statistics.median(phases[f"{name} cpu"])
            print(f"| {name} | {w * 1e3:.2f} | {c * 1e3:.2f} |")


if __name__ == "__main__":
    main()
