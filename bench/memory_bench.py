"""Peak memory of a 1-hour simulated run recorded to MCAP (or to Rerun): flat or not.

    python bench/memory_bench.py [--scenario gallop-thesis-10ms] [--hours 1] [--sink mcap|rerun]

Runs the scenario to the given simulated time through `run_to_sinks` with an McapSink at its default
cadence (geometry at every frame, frames at the scenario's cadence), or with `--sink rerun` the .rrd
sink of `gallop run --rrd` (RerunSink on an rr.FileSink, every frame), and samples the resident set
size (/proc/self/statm) at every 5 % of the run; prints the samples, the peak (getrusage ru_maxrss)
and the file size. Memory is flat when the RSS after the first 5 % stays within a few MB. Takes ~2 minutes.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gallop_viz.recording.sink import McapSink  # noqa: E402
from gallop_viz.sinks.base import run_to_sinks  # noqa: E402
from solver import Simulation, load_scenario  # noqa: E402


def rss_mb(pid: int | str = "self") -> float:
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="gallop-thesis-10ms")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--sink", choices=("mcap", "rerun"), default="mcap")
    a = ap.parse_args()
    sc = load_scenario(a.scenario).with_overrides(t_end_s=3600.0 * a.hours)
    sim = Simulation(sc)
    n_frames = sim.n_steps // sim.every_steps + 1
    print(f"{a.scenario}: {sim.n_steps} steps, ~{n_frames} frames, kernels {sim.scheme.kernels}, RSS {rss_mb():.1f} MB")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"run.{'mcap' if a.sink == 'mcap' else 'rrd'}"
        if a.sink == "mcap":
            sink = McapSink(path, scenario=sc)
        else:
            import rerun as rr

            from gallop_viz.rerun.sink import RerunSink

            rec = rr.RecordingStream("gallop-bench", recording_id="memory")
            rec.set_sinks(rr.FileSink(str(path)))
            sink = RerunSink(rec)

        def sample(t: float) -> tuple[float, float]:
            return t, rss_mb()

        t0 = time.perf_counter()
        samples = []
        for i, f in enumerate(run_to_sinks(sim.info(), sim.frames(), [sink], sim.stats)):
            if i % max(1, n_frames // 20) == 0:
                samples.append(sample(f.t_s))
        sink.wait()  # the file complete (both sinks complete theirs at `end`)
        wall = time.perf_counter() - t0
        size = path.stat().st_size / 2**20
        samples.append(sample(sim.stats.t_star and sim.statics.seconds(sim.stats.t_star)))
    print("| simulated [s] | RSS [MB] |\n|---|---|")
    for t, r in samples:
        print(f"| {t:.0f} | {r:.1f} |")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    after = [r for t, r in samples[1:]]
    print(f"\nwall {wall:.1f} s (solver {sim.stats.solver_wall_s:.1f} s), {a.sink} file {size:.0f} MB, "
          f"peak RSS {peak:.1f} MB, "
          f"RSS from 5 % to the end: {min(after):.1f} .. {max(after):.1f} MB")  # fmt: skip


if __name__ == "__main__":
    main()
