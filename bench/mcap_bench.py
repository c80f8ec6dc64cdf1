"""Cost of MCAP recording and reading, per frame (run: python bench/mcap_bench.py).

Runs thesis-8m (1001 frames, 2 spans of 101 points) three ways - no sink, McapSink with geometry
every frame, and every 10th frame - then reads the file back (metadata + scalars, and all frames).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario


def timed_run(sinks_for) -> tuple[float, int]:
    sim = Simulation(load_scenario("thesis-8m"))
    start = time.perf_counter()
    n = sum(1 for _ in run_to_sinks(sim.info(), sim.frames(), sinks_for(), sim.stats))
    return time.perf_counter() - start, n


def main() -> None:
    base, n = timed_run(list)
    print(f"solver alone          {base:.3f} s for {n} frames")
    with tempfile.TemporaryDirectory() as tmp:
        for every in (1, 10):
            path = Path(tmp) / f"g{every}.mcap"
            wall, _ = timed_run(lambda p=path, e=every: [McapSink(p, geometry_every=e)])
            size = path.stat().st_size / 1e6
            print(f"mcap geometry every {every:2d}: +{(wall - base) / n * 1e3:.3f} ms/frame, {size:.2f} MB")
            start = time.perf_counter()
            rec = open_recording(path)
            t_open = time.perf_counter() - start
            start = time.perf_counter()
            k = sum(1 for _ in rec.frames())
            t_frames = time.perf_counter() - start
            print(f"  read: open {t_open * 1e3:.1f} ms, frames {t_frames / k * 1e3:.3f} ms/frame ({k} frames)")


if __name__ == "__main__":
    main()
