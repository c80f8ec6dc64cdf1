"""Cost of MCAP recording by part, and of reading it back (run: python bench/mcap_bench.py [--repeat 3]).

The solver's batches of two runs are computed first - thesis-8m for 60 s (2443 frames of 2 x 101 points,
2-D, 40 frames a simulated second) and the 3-D galloping run gallop-thesis-10ms for 600 s (5051 frames
of 2 x 41 points, 8.4 a second) - then written by McapSink.write_batch alone, so the figures are the
sink's: CPU time (user + system of this process) and wall per frame, the best of --repeat, for the
default (lz4, geometry at most 10 a simulated second), zstd, no compression, geometry at every frame,
at most 30 a second, and none at all (the scalars alone). Then the file of the default is read back
(`open_recording`: metadata and scalars; `frames()`: every frame). `bench/sinks_bench.py` measures
the sinks as `gallop run` feeds them, side by side with main before the redesign.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gallop_viz.recording.reader import open_recording  # noqa: E402
from gallop_viz.recording.sink import McapSink  # noqa: E402
from solver import Simulation, load_scenario  # noqa: E402

VARIANTS = {
    "default (lz4, <= 10 Hz)": {},
    "zstd": {"compression": "zstd"},
    "uncompressed": {"compression": None},
    "geometry every frame": {"geometry_every": 1},
    "geometry <= 30 Hz": {"geometry_hz": 30.0},
    "scalars only": {"geometry_every": 10**9},  # the first frame's and the last one's geometry
}


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    cases = {
        "thesis-8m 60 s": load_scenario("thesis-8m").with_overrides(t_end_s=60.0),
        "gallop-thesis-10ms 600 s": load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=600.0),
    }
    print("| case | sink | CPU [us/frame] | wall [us/frame] | geometry frames | file [MB] |\n|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, sc in cases.items():
            sim = Simulation(sc)
            info, batches = sim.info(), list(sim.batches())
            n = sum(len(b) for b in batches)
            path = Path(tmp) / "run.mcap"
            for label, kw in VARIANTS.items():
                best = (float("inf"), float("inf"))
                for _ in range(a.repeat):
                    sink = McapSink(path, scenario=sc, **kw)
                    t0, c0 = time.perf_counter(), cpu_s()
                    sink.begin(info)
                    for b in batches:
                        sink.write_batch(b)
                    sink.end(sim.stats)
                    best = min(best, ((cpu_s() - c0) / n * 1e6, (time.perf_counter() - t0) / n * 1e6))
                size = path.stat().st_size / 1e6
                print(f"| {name} | {label} | {best[0]:.1f} | {best[1]:.1f} | {sink.geometry_frames} | {size:.2f} |")
            sink = McapSink(path, scenario=sc)
            sink.begin(info)
            for b in batches:
                sink.write_batch(b)
            sink.end(sim.stats)
            t0 = time.perf_counter()
            rec = open_recording(path)
            t_open = time.perf_counter() - t0
            t0 = time.perf_counter()
            k = sum(1 for _ in rec.frames())
            t_frames = time.perf_counter() - t0
            print(f"| {name} | read back | open {t_open * 1e3:.0f} ms | frames {t_frames / k * 1e6:.0f} us/frame | | |")


if __name__ == "__main__":
    main()
