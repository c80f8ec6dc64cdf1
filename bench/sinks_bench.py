"""What each sink costs a user, per frame and per run, side by side with main before the redesign.

    python bench/sinks_bench.py [--ref /work/ref] [--sinks mcap,csv,rerun] [--cases 8m,60s,1h] [--repeat 3]

Cases: `8m` thesis-8m as shipped (`gallop run thesis-8m`: 1001 frames of 2 x 101 points), `60s` the
same line for 60 s of simulated time, `1h` the 1-hour 3-D galloping run (gallop-thesis-10ms to t_end
3600 s: 30,296 frames of 2 x 41 points). Each sink at its default cadence, fed as `gallop run` feeds
it: in this tree batches (`run_batches_to_sinks` on `Simulation.batches()`), in the reference tree
(--ref: main before the redesign, run as a subprocess with PYTHONPATH there) frames (`run_to_sinks`).
The median of --repeat interleaved runs of the bare run (no sink) and of each sink, in one process
after a warm-up of each. Reported, per sink:

- per run [ms]: the time in the sink's `begin`, `end` and `wait` (opening, closing and completing its
  file: what a run pays however short it is);
- per frame [us]: (wall with the sink - bare wall - per run) / frames.

Issue 18's budget: at most 25 us a frame plus 20 ms a run. Imports are not counted (done before the
timed runs; `python -X importtime` shows them). Takes ~2 minutes per tree for the three cases.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {"8m": ("thesis-8m", None), "60s": ("thesis-8m", 60.0), "1h": ("gallop-thesis-10ms", 3600.0)}


class Timed:
    """A sink whose begin, end and wait are timed (`per_run`); everything else passes through."""

    def __init__(self, sink) -> None:
        self.sink, self.per_run = sink, 0.0

    def __getattr__(self, name):
        return getattr(self.sink, name)

    def _timed(self, name, *args):
        t0 = time.perf_counter()
        try:
            return getattr(self.sink, name)(*args)
        finally:
            self.per_run += time.perf_counter() - t0

    def begin(self, info):
        return self._timed("begin", info)

    def end(self, stats, error=None):
        return self._timed("end", stats, error)

    def wait(self):
        if hasattr(self.sink, "wait"):
            self._timed("wait")


def _tree():
    """(make(kind, tmp, scenario) -> sinks, run(scenario, sinks) -> frames) of the tree on sys.path."""
    from solver import Simulation

    try:
        from gallop_viz.recording.sink import McapSink
    except ImportError:  # main before the redesign
        from gallop_viz.mcap_sink import McapSink
        from gallop_viz.rerun_proc import RerunProcessSink, start_worker

        from gallop_viz.sinks import CsvSink, run_to_sinks

        start_worker()

        def make(kind, tmp, sc):
            if kind == "rerun":  # what `gallop run --rrd` did: the Rerun worker process
                return [RerunProcessSink(rrd=tmp / "run.rrd")]
            return [
                {"mcap": lambda: McapSink(tmp / "run.mcap", scenario=sc), "csv": lambda: CsvSink(tmp / "run.csv")}[
                    kind
                ]()
            ]

        def run(sc, sinks):
            sim = Simulation(sc)
            return sum(1 for _ in run_to_sinks(sim.info(), sim.frames(), sinks, sim.stats))

        return make, run
    from gallop_viz.sinks.base import CsvSink, run_batches_to_sinks

    def make(kind, tmp, sc):
        if kind == "rerun":  # what `gallop run --rrd` does: RerunSink on a file
            import rerun as rr

            from gallop_viz.rerun.sink import RerunSink

            rec = rr.RecordingStream("gallop-bench", recording_id=f"bench-{time.time_ns()}")
            rec.set_sinks(rr.FileSink(str(tmp / "run.rrd")))
            return [RerunSink(rec)]
        return [
            {"mcap": lambda: McapSink(tmp / "run.mcap", scenario=sc), "csv": lambda: CsvSink(tmp / "run.csv")}[kind]()
        ]

    def run(sc, sinks):
        sim = Simulation(sc)
        return sum(len(b) for b in run_batches_to_sinks(sim.info(), sim.batches(), sinks, sim.stats))

    return make, run


def measure(cases: list[str], sinks: list[str], repeat: int) -> dict:
    """{case: {"frames", "bare_ms", sink: {"per_frame_us", "per_run_ms", "file_mb"}}} in this tree."""
    from solver import load_scenario

    make, run = _tree()
    out: dict = {}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for case in cases:
            name, t_end = CASES[case]
            sc = load_scenario(name)
            sc = sc if t_end is None else sc.with_overrides(t_end_s=t_end)

            def once(kind, sc=sc):
                for old in tmp.iterdir():
                    old.unlink()
                timed = [] if kind == "bare" else [Timed(s) for s in make(kind, tmp, sc)]
                t0 = time.perf_counter()
                n = run(sc, timed)
                for s in timed:
                    s.wait()
                wall = time.perf_counter() - t0
                size = sum(p.stat().st_size for p in tmp.iterdir())
                return wall, sum(s.per_run for s in timed), n, size

            kinds = ["bare", *sinks]
            got = {k: [] for k in kinds}
            for k in kinds:
                once(k)  # warm-up: kernels, imports, first files
            for _ in range(repeat):
                for k in kinds:  # interleaved: drifts of a shared machine hit every kind alike
                    got[k].append(once(k))
            bare = statistics.median(w for w, _, _, _ in got["bare"])
            n = got["bare"][0][2]
            res = {"frames": n, "bare_ms": bare * 1e3}
            for k in sinks:
                wall = statistics.median(w for w, _, _, _ in got[k])
                per_run = statistics.median(r for _, r, _, _ in got[k])
                res[k] = {
                    "per_frame_us": (wall - bare - per_run) / n * 1e6,
                    "per_run_ms": per_run * 1e3,
                    "file_mb": got[k][-1][3] / 1e6,
                }
            out[case] = res
            print(f"  {case}: done", file=sys.stderr)
    return out


def _in(tree: Path, a: argparse.Namespace) -> dict:
    """`measure` run in another tree (a subprocess with PYTHONPATH there)."""
    cmd = [sys.executable, __file__, "--json", "--cases", a.cases, "--sinks", a.sinks, "--repeat", str(a.repeat)]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(proc.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", type=Path, help="the tree of main before the redesign, e.g. /work/ref")
    ap.add_argument("--sinks", default="mcap", help="comma-separated: mcap, csv, rerun (default mcap)")
    ap.add_argument("--cases", default="8m,60s,1h")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print this tree's figures as JSON")
    a = ap.parse_args()
    cases, sinks = a.cases.split(","), a.sinks.split(",")
    if a.json:
        print(json.dumps(measure(cases, sinks, a.repeat)))
        return
    here = Path(__file__).resolve().parents[1]
    trees = {"new": _in(here, a)}
    if a.ref is not None:
        trees["ref"] = _in(a.ref.resolve(), a)
    names = list(trees)
    print("| case | frames | sink | bare [ms] | per frame [us] | per run [ms] | file [MB] |")
    print("|---|---|---|---|---|---|---|")
    for case in cases:
        for sink in sinks:

            def col(key, fmt, case=case, sink=sink):
                vals = [trees[t][case][sink][key] if sink else trees[t][case][key] for t in names]
                return " / ".join(format(v, fmt) for v in vals)

            n = trees["new"][case]["frames"]
            print(
                f"| {case} | {n} | {sink} | {col('bare_ms', '.0f', sink=None)} | {col('per_frame_us', '.1f')} "
                f"| {col('per_run_ms', '.1f')} | {col('file_mb', '.2f')} |"
            )
    print(f"\n(each cell: {' / '.join(names)}; budget: 25 us a frame + 20 ms a run)")


if __name__ == "__main__":
    main()
