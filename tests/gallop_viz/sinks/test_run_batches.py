"""run_batches_to_sinks and its per-frame form: every sink sees every frame in order, a sink that paces
makes the sinks after it take the frames one at a time, `end` comes however the run stops."""

from __future__ import annotations

import pytest

from gallop_viz.sinks.base import Sink, run_batches_to_sinks, run_to_sinks
from solver import Simulation, load_scenario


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
