"""Native batches (`Simulation.batches`, `compiled_loop.batches`: the run driver fills a FrameBatch per call)
in batches of one frame against batches of many and `frames()`: the same compiled functions on the same
numbers, so frames, statistics, errors and the final state agree bit for bit however the run is cut."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.errors import SimulationError, StabilityError
from solver.run import compiled_loop
from solver.run.batch import FrameBatch
from solver.scenario import parse_scenario, scenario_to_dict
from solver.schemes import kernels

pytest.importorskip("numba")


def _run(monkeypatch, sc, size: int | None, stop_after: int | None = None, tweak=None):
    """size: frames of `batches(size)`, None: `frames()`."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sim = Simulation(sc)
    if tweak is not None:
        tweak(sim)
    assert compiled_loop.kernel(sim) is not None
    frames, error, sizes = [], None, []
    it = sim.frames() if size is None else sim.batches(size)
    try:
        for item in it:
            if isinstance(item, FrameBatch):
                sizes.append(len(item))
                frames.extend(item.frames())
            else:
                frames.append(item)
            if stop_after is not None and len(frames) >= stop_after:
                break
    except (StabilityError, SimulationError) as exc:
        error = f"{type(exc).__name__}: {exc}"
    if size is not None:
        assert all(0 < k <= size for k in sizes)
    return sim, frames[:stop_after] if stop_after else frames, error


def _same_frames(fa, fb) -> None:
    assert len(fa) == len(fb) > 0
    for x, y in zip(fa, fb, strict=True):
        for fld in dataclasses.fields(x):
            if not fld.compare:
                continue
            u, v = getattr(x, fld.name), getattr(y, fld.name)
            if isinstance(u, np.ndarray | float) or isinstance(v, np.ndarray | float):
                assert np.array_equal(u, v, equal_nan=True), (x.step, fld.name)  # a poisoned state: nan energy
            else:
                assert u == v, (x.step, fld.name, u, v)


def _compare(monkeypatch, sc, **kw):
    a, fa, ea = _run(monkeypatch, sc, 256, **kw)
    b, fb, eb = _run(monkeypatch, sc, 1, **kw)
    c, fc, ec = _run(monkeypatch, sc, None, **kw)
    _same_frames(fa, fb)
    _same_frames(fa, fc)
    assert ea == eb == ec
    if kw.get("stop_after") is None:
        for x in (b, c):
            sa, sb = dataclasses.asdict(a.stats), dataclasses.asdict(x.stats)
            sa.pop("solver_wall_s"), sb.pop("solver_wall_s")
            assert sa == sb
    return a, b, fa, ea


def _wind(**kw):
    return load_scenario("gallop-thesis-10ms").with_overrides(**({"t_end_s": 6.0} | kw))


def _slack_case():
    """thesis-15m (released from 15 m: goes slack, unloads a string) in the 10 m/s wind with damping."""
    w = scenario_to_dict(load_scenario("gallop-thesis-10ms"))
    d = scenario_to_dict(load_scenario("thesis-15m"))
    d |= {"wind": w["wind"], "damping": w["damping"], "numerics": w["numerics"] | {"cells_per_span": 20}}
    d["line"]["diameter_m"] = w["line"]["diameter_m"]
    return parse_scenario(d, "slack-in-wind")


@pytest.mark.parametrize("every", [1, 3, 7])
def test_batch_sizes_give_the_same_run(monkeypatch, every):
    """Frames (every field), statistics, state and accumulators bit for bit; the frames are views of the
    rows of their batch."""
    a, b, frames, _ = _compare(monkeypatch, _wind(every_steps=every))
    assert len(frames) > 20
    assert np.array_equal(a.scheme.v, b.scheme.v) and np.array_equal(a.scheme.w, b.scheme.w)
    assert a.scheme.t_star == b.scheme.t_star
    assert (a.work_star, a.loss_star) == (b.work_star, b.loss_star) and a.work_star > 0.0
    assert all(f.cable_xyz.base is not None for f in frames)


@pytest.mark.parametrize("scheme", ["upwind", "ader3", "ader3-eno", "ader4", "modal"])
def test_every_scheme_in_batches(monkeypatch, scheme):
    """Every kind of compiled step through the one driver: batches of one and of many frames agree."""
    sc = load_scenario("thesis-15m").with_overrides(scheme=scheme, cells_per_span=20, t_end_s=3.0, every_steps=7)
    a, _, frames, _ = _compare(monkeypatch, sc)
    assert len(frames) > 10 and a.stats.unloaded_events


def test_calls_split_the_frames(monkeypatch):
    """A call capped at a few frames: batches cross the cap unchanged, and a batch is never larger than asked."""
    monkeypatch.setattr(compiled_loop, "MAX_CELL_STEPS", 500)
    _, _, frames, _ = _compare(monkeypatch, _wind(every_steps=2))
    sim = Simulation(_wind(every_steps=2))
    sizes = [len(b) for b in sim.batches(256)]
    assert max(sizes) < 256 and sum(sizes) == len(frames)


def test_slack_and_unloaded_strings(monkeypatch):
    """Slack intervals (one open at a frame is reported with it), unloaded supports: the same records."""
    a, _, frames, _ = _compare(monkeypatch, _slack_case().with_overrides(cells_per_span=100))  # unloads at 1.71 s
    assert a.stats.slack_intervals_star and a.stats.unloaded_events
    assert any(f.slack for f in frames)


def test_unstable_step_cut_and_non_finite_stop_alike(monkeypatch):
    """A time step beyond the limit is cut at the same step whatever the batches (`step_choice`); a state made
    non-finite: the same frames before, the same error."""

    def faster(sim):  # c dt/ds just under the limit at the start: over it once the tension swings up
        courant = np.sqrt(sim.T0) * sim.dt_star / sim.scheme.ds_min
        sim.dt_star *= 0.995 * sim.scheme.cfl_limit / courant

    a, _, frames, error = _compare(monkeypatch, _wind(every_steps=2, t_end_s=30.0), tweak=faster)
    assert error is None and a.stats.step_changes and len(frames) > 3

    def poison(sim):
        sim.scheme.v[1, 5] = np.nan

    _, _, frames, error = _compare(monkeypatch, _wind(every_steps=2), tweak=poison)
    assert error.startswith("SimulationError") and len(frames) == 1


def test_consumer_that_stops_early(monkeypatch):
    """Breaking out of the loop: the frames handed out so far are the same."""
    _, _, frames, _ = _compare(monkeypatch, _wind(every_steps=1), stop_after=40)
    assert len(frames) == 40


def test_schedule():
    assert compiled_loop.schedule(0, 3, 10, 100) == [3, 3, 3, 1]
    assert compiled_loop.schedule(0, 3, 10, 100, start=True) == [0, 3, 3, 3, 1]
    assert compiled_loop.schedule(4, 3, 10, 2) == [2, 3]
    assert compiled_loop.schedule(10, 3, 10, 5) == []
