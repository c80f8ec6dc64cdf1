"""run_batches_to_sinks and its per-frame form: every sink sees every frame in order, a sink that paces
makes the sinks after it take the frames one at a time, `end` comes however the run stops."""

from __future__ import annotations

import numpy as np
import pytest

from gallop_viz.sinks.base import BatchBuffer, Sink, run_batches_to_sinks, run_to_sinks
from solver import Simulation, load_scenario
from solver.run.batch import FrameBatch


class Log(Sink):
    def __init__(self, name, events, paces=False):
        self.name, self.events, self.paces = name, events, paces

    def write_batch(self, batch):
        self.events.append((self.name, [int(s) for s in batch.step]))

    def end(self, stats, error=None):
        self.events.append((self.name, "end", type(error).__name__ if error else None))


@pytest.fixture(scope="module")
def run():
    sim = Simulation(load_scenario("thesis-8m").with_overrides(t_end_s=1.0))
    return sim.info(), list(sim.batches(size=8))


def test_sinks_after_a_pacer_take_each_frame_in_turn(run):
    info, batches = run
    events = []
    sinks = [Log("csv", events), Log("pacer", events, paces=True), Log("viewer", events)]
    assert list(run_batches_to_sinks(info, batches, sinks)) == batches
    steps = [int(s) for b in batches for s in b.step]
    assert [s for name, got, *_ in events if name == "csv" for s in (got if got != "end" else [])] == steps
    first = events[: 1 + 2 * len(batches[0])]  # the whole batch to the sink before, then frame by frame
    assert first[0] == ("csv", steps[: len(batches[0])])
    assert first[1:] == [(n, [s]) for s in steps[: len(batches[0])] for n in ("pacer", "viewer")]
    assert [e[0] for e in events[-3:]] == ["csv", "pacer", "viewer"] and all(e[1] == "end" for e in events[-3:])


def test_per_frame_form_gives_the_frames_themselves_and_ends_on_interrupt(run):
    info, batches = run
    frames = [f for b in batches for f in b.frames()]
    events = []
    gen = run_to_sinks(info, iter(frames), [Log("a", events)])
    got = [next(gen) for _ in range(5)]
    assert all(g is f for g, f in zip(got, frames, strict=False))
    with pytest.raises(KeyboardInterrupt):  # like Ctrl-C in the loop: `end` is told, then it goes on up
        gen.throw(KeyboardInterrupt)
    assert events[-1] == ("a", "end", "KeyboardInterrupt")
    assert [e[1] for e in events[:-1]] == [[f.step] for f in frames[:5]]


def test_batch_buffer_gathers_small_batches_into_whole_ones(run):
    info, batches = run
    frames = [f for b in batches for f in b.frames()]
    whole = FrameBatch.of_frames(frames)
    buf, got = BatchBuffer(rows=10), []
    cuts = [0, 3, 4, 9, 25, 26, 30, len(frames)]  # smaller and larger than the buffer, one of 16 passes through
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        for ready in buf.add(whole.slice(a, b)):
            got.append((len(ready), ready.scalars.copy(), ready.cable_xyz.copy()))  # the buffer is reused
    got += [(len(r), r.scalars.copy(), r.cable_xyz.copy()) for r in buf.flush()]
    assert list(buf.flush()) == []
    assert [n for n, *_ in got] == [9, 16, 5, len(frames) - 30]
    assert np.array_equal(np.concatenate([s for _, s, _ in got]), whole.scalars)
    assert np.array_equal(np.concatenate([c for *_, c in got]), whole.cable_xyz)
