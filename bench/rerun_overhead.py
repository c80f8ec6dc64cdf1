"""Logging overhead of the Rerun file sink: wall time of a run with no sink vs with RerunSink
writing an .rrd at the default decimation (every frame; a frame every 10 solver steps).

    python bench/rerun_overhead.py [--scenario thesis-8m] [--repeat 5] [--every 1]

Prints the median wall time of each and their ratio. Takes ~15 s on 2 cores.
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

from gallop_viz.rerun_sink import RerunSink  # noqa: E402
from gallop_viz.sinks import run_to_sinks  # noqa: E402
from solver import Simulation, load_scenario  # noqa: E402


def timed_run(scenario: str, rrd: Path | None, every: int) -> tuple[float, int]:
    sim = Simulation(load_scenario(scenario))
    sinks = []
    if rrd is not None:
        rec = rr.RecordingStream("gallop-bench", recording_id=f"bench-{time.time_ns()}")
        rec.set_sinks(rr.FileSink(str(rrd)))
        sinks.append(RerunSink(rec, every=every))
    start = time.perf_counter()
    n = 0
    for _ in run_to_sinks(sim.info(), sim.frames(), sinks, sim.stats):
        n += 1
    return time.perf_counter() - start, n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis-8m")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--every", type=int, default=1, help="RerunSink decimation (default 1)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        timed_run(args.scenario, None, 1)  # warm-up (imports, caches)
        bare, logged = [], []
        for _ in range(args.repeat):
            bare.append(timed_run(args.scenario, None, 1)[0])
            t, n = timed_run(args.scenario, rrd, args.every)
            logged.append(t)
        size = rrd.stat().st_size
    b, r = statistics.median(bare), statistics.median(logged)
    print(f"scenario {args.scenario}: {n} frames, rerun every {args.every} frame(s), .rrd {size / 1e6:.2f} MB")
    print(f"no sink        median {b:.3f} s  (runs: {', '.join(f'{x:.3f}' for x in bare)})")
    print(f"rerun file     median {r:.3f} s  (runs: {', '.join(f'{x:.3f}' for x in logged)})")
    print(f"ratio          {r / b:.2f}  ({1e3 * (r - b) / n:.3f} ms per frame)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
