"""Forced ader3 in blocks of frames (`solver/block_loop.py`, `ader3_frames_nb.advance_frames`) against the
per-frame compiled loop (`compiled_loop.frames`, GALLOP_FRAME_BLOCKS=0): the same compiled functions on
the same numbers, so frames, statistics, errors and the final state agree bit for bit."""

from __future__ import annotations

import dataclasses
import weakref

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.errors import SimulationError, StabilityError
from solver.run import block_loop
from solver.run import frames as frames_mod
from solver.scenario import parse_scenario, scenario_to_dict
from solver.schemes import kernels

pytest.importorskip("numba")


def _run(monkeypatch, sc, blocks: bool, stop_after: int | None = None, tweak=None):
    monkeypatch.setenv(kernels.ENV, "numba")
    monkeypatch.setenv(block_loop.ENV, "1" if blocks else "0")
    sim = Simulation(sc)
    if tweak is not None:
        tweak(sim)
    assert block_loop.applies(sim) == blocks
    frames, error = [], None
    try:
        for f in sim.frames():
            frames.append(f)
            if stop_after is not None and len(frames) == stop_after:
                break
    except (StabilityError, SimulationError) as exc:
        error = f"{type(exc).__name__}: {exc}"
    return sim, frames, error


def _same_frames(fa, fb) -> None:
    assert len(fa) == len(fb) > 0
    for x, y in zip(fa, fb, strict=True):
        for fld in dataclasses.fields(x):
            if not fld.compare:
                continue
            u, v = getattr(x, fld.name), getattr(y, fld.name)
            if isinstance(u, np.ndarray) or isinstance(v, np.ndarray):
                assert np.array_equal(u, v), (x.step, fld.name)
            else:
                assert u == v, (x.step, fld.name, u, v)


def _compare(monkeypatch, sc, **kw):
    a, fa, ea = _run(monkeypatch, sc, True, **kw)
    b, fb, eb = _run(monkeypatch, sc, False, **kw)
    _same_frames(fa, fb)
    assert ea == eb
    sa, sb = dataclasses.asdict(a.stats), dataclasses.asdict(b.stats)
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
def test_blocks_match_frame_by_frame(monkeypatch, every):
    """Frames (every field, the block rows' arrays), statistics, state and accumulators bit for bit."""
    a, b, frames, _ = _compare(monkeypatch, _wind(every_steps=every))
    assert len(frames) > 20
    assert np.array_equal(a.scheme.v, b.scheme.v) and np.array_equal(a.scheme.w, b.scheme.w)
    assert a.scheme.t_star == b.scheme.t_star
    assert (a.work_star, a.loss_star) == (b.work_star, b.loss_star) and a.work_star > 0.0
    # the frames' arrays are rows of the FrameBlocks: several blocks, views of their rows
    blocks = {id(f.block_row[0]) for f in frames[1:]}
    assert all(f.cable_xyz.base is not None for f in frames[1:])
    assert len(blocks) >= 1


def test_calls_and_blocks_split_the_frames(monkeypatch):
    """A call capped at a few frames and blocks of a few rows: frames cross both boundaries unchanged."""
    monkeypatch.setattr(block_loop, "MAX_CELL_STEPS", 500)
    a, _, frames, _ = _compare(monkeypatch, _wind(every_steps=2))
    assert len({id(f.block_row[0]) for f in frames[1:]}) == 1  # 2 spans x 41 points: one 256-row block
    monkeypatch.setattr(block_loop, "MAX_CELL_STEPS", 100_000)
    sc = _wind(every_steps=1, t_end_s=30.0)
    _, _, frames, _ = _compare(monkeypatch, sc)
    assert len({id(f.block_row[0]) for f in frames[1:]}) >= 3  # more than 256 frames: several blocks


def test_slack_and_unloaded_strings(monkeypatch):
    """Slack intervals (one open at a frame is reported with it), unloaded supports: the same records."""
    a, _, frames, _ = _compare(monkeypatch, _slack_case())
    assert a.stats.slack_intervals_star and a.stats.unloaded_events
    assert any(f.slack for f in frames)


def test_unstable_and_non_finite_stop_alike(monkeypatch):
    """A time step beyond the limit and a state made non-finite: the same frames before, the same error."""

    def faster(sim):  # c dt/ds just under the limit at the start: over it once the tension swings up
        courant = np.sqrt(sim.T0) * sim.dt_star / sim.scheme.ds_min
        sim.dt_star *= 0.995 * sim.scheme.cfl_limit / courant

    _, _, frames, error = _compare(monkeypatch, _wind(every_steps=2, t_end_s=30.0), tweak=faster)
    assert error.startswith("StabilityError") and len(frames) > 3

    def poison(sim):
        sim.scheme.v[1, 5] = np.nan

    _, _, frames, error = _compare(monkeypatch, _wind(every_steps=2), tweak=poison)
    assert error.startswith("SimulationError") and len(frames) == 1


def test_consumer_that_stops_early(monkeypatch):
    """Breaking out of the loop: the frames handed out so far are the same."""
    _, _, frames, _ = _compare(monkeypatch, _wind(every_steps=1), stop_after=40)
    assert len(frames) == 40


def test_schedule():
    assert block_loop.schedule(0, 3, 10, 100) == [3, 3, 3, 1]
    assert block_loop.schedule(4, 3, 10, 2) == [2, 3]
    assert block_loop.schedule(10, 3, 10, 5) == []


def test_stacked_fields_views_copies_and_values(monkeypatch):
    """`stacked_fields`: the block rows as views for consecutive rows of one block, one concatenation
    across blocks, copies when a frame's array was replaced or a frame has no block; always the values of
    `np.stack`."""
    from solver.run.frames import BLOCK_FIELDS, stacked, stacked_fields

    _, frames, _ = _run(monkeypatch, _wind(every_steps=1, t_end_s=24.0), True)
    names = BLOCK_FIELDS
    blocks = [f.block_row[0] for f in frames[1:]]
    cut = next(i for i in range(1, len(blocks)) if blocks[i] is not blocks[i - 1]) + 1  # first frame of block 2

    def check(batch, views: bool):
        got = stacked_fields(batch, names)
        for name, a in zip(names, got, strict=True):
            assert np.array_equal(a, np.stack([getattr(f, name) for f in batch]))
            assert np.array_equal(a, stacked(batch, name))
            assert (a.base is getattr(batch[0].block_row[0], name)) == views, name

    check(frames[5:40], views=True)
    check(frames[cut - 10 : cut + 10], views=False)  # two blocks: concatenated
    moved = dataclasses.replace(frames[7], cable_xyz=frames[7].cable_xyz.copy())
    assert moved.block_row is None and dataclasses.replace(frames[7]).block_row is None  # replace drops it
    check([*frames[5:7], moved, *frames[8:12]], views=False)
    check([*frames[5:7], frames[0], *frames[8:12]], views=False)  # out of order: runs of one row


@pytest.mark.parametrize(
    "name, blocks", [("gallop-thesis-10ms", True), ("gallop-thesis-10ms", False), ("thesis-8m", False)]
)
def test_block_scalars_are_the_frames_numbers(monkeypatch, name, blocks):
    """A FrameBlock's `scalars` row is its frame's numbers (solver.run.frames.SCALARS), filled in compiled
    code (`frame_nb.frame_arrays`) for the block loop and the per-frame compiled loop alike, and the
    numbers are those of the numpy reference frame to round-off; a replaced frame (no block) stacks
    its own numbers."""
    from solver.run.frames import SCALARS, stacked

    sc = load_scenario(name).with_overrides(t_end_s=6.0)
    if name == "thesis-8m":
        assert not block_loop.applies(Simulation(sc))  # unforced: the per-frame compiled loop
        monkeypatch.setenv(kernels.ENV, "numba")
        frames = list(Simulation(sc).frames())
    else:
        _, frames, _ = _run(monkeypatch, sc, blocks)
    for f in frames:
        block, row = f.block_row
        want = [float(getattr(f, n)) for n in SCALARS]
        assert block.scalars[row].tolist() == want and f.scalars.tolist() == want
        assert type(f.step) is int and type(f.slack) is bool
    monkeypatch.setenv(kernels.ENV, "numpy")
    ref = list(Simulation(sc).frames())
    assert all(f.block_row is None for f in ref)
    got, exp = stacked(frames, "scalars"), stacked(ref, "scalars")
    assert got.shape == exp.shape == (len(ref), len(SCALARS))
    assert np.array_equal(got[:, :2], exp[:, :2])  # step, slack
    assert np.allclose(got[:, 2:], exp[:, 2:], rtol=1e-9, atol=1e-9 * np.abs(exp[:, 2:]).max(axis=0) + 1e-12)
    moved = [dataclasses.replace(f, tension_N=f.tension_N + 1.0) for f in frames[:3]]
    assert np.array_equal(stacked(moved, "scalars")[:, SCALARS.index("tension_N")], got[:3, 4] + 1.0)


def _retired_block(hold):
    """A retired block, by a weak reference, and what `hold` made of it (the only thing holding it)."""
    block = frames_mod.FrameBlock.empty(4, 2, 5, 1)
    block.retire()
    return weakref.ref(block), hold(block)


@pytest.mark.parametrize("hold", [lambda b: b.cable_xyz[1], lambda b: frames_mod.Frame.of_row(b, 2), lambda b: [b]])
def test_retired_blocks_are_filled_again_only_when_nothing_holds_them(hold):
    """`FrameBlock.reused` hands out a retired block only when no view of its arrays, frame of it or
    other reference holds it; frames kept from one run keep their values through the next run's."""
    fr = frames_mod
    fr._RETIRED.clear()
    retired, held = _retired_block(hold)
    assert fr.FrameBlock.reused(4, 2, 5, 1) is not retired()
    del held
    assert fr.FrameBlock.reused(4, 2, 5, 2) is not retired()  # another shape
    assert fr.FrameBlock.reused(4, 2, 5, 1) is retired() and not fr._RETIRED

    sc = load_scenario("thesis-8m").with_overrides(t_end_s=8.0)  # 801 frames: 4 blocks of 216
    kept = list(Simulation(sc).frames())
    before = [(f.t_s, f.cable_xyz.copy(), f.support_pull_N.copy()) for f in kept]
    again = Simulation(load_scenario("thesis-6m").with_overrides(t_end_s=8.0))  # other numbers, same shapes
    used = [id(f.block_row[0]) for f in again.frames()]  # frames let go at once: blocks filled again
    assert len(used) == len(kept) and len(set(used)) == 2  # 4 blocks' worth in 2 blocks
    assert not set(used) & {id(f.block_row[0]) for f in kept}
    for f, (t, cable, pull) in zip(kept, before, strict=True):
        assert f.t_s == t and np.array_equal(f.cable_xyz, cable) and np.array_equal(f.support_pull_N, pull)
