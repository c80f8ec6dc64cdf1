"""The run loop of `Simulation.frames` for forced ader3 in blocks of frames: one compiled call steps and
builds many frames (`schemes/ader3_frames_nb.advance_frames`), Python then hands them out one by one.

The same steps, frames and statistics as `compiled_loop.frames` (bit for bit: the same compiled
functions on the same numbers; tests/test_frame_blocks.py), without the Python between two frames. A
call runs at most `MAX_CELL_STEPS` cell-steps (20-30 ms of forced steps here) and the frames left in the
current `FrameBlock`, so a live viewer still gets frames in small bursts and a block's frames stay
views of its rows. The generator runs that far ahead of its consumer: a consumer that stops early
finds the solver's state (not its frames or statistics) up to one call ahead. `solver_wall_s`
includes the compiled frame building here (a few us a frame).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator

import numpy as np

from solver.run import compiled_loop
from solver.run.compiled_loop import stop, track, unloaded_events
from solver.run.frames import Frame

#: Environment variable: "0" turns the blocks off (the per-frame compiled loop runs instead).
ENV = "GALLOP_FRAME_BLOCKS"
#: Cell-steps of one compiled call at most (frames stay whole: at least one frame a call).
MAX_CELL_STEPS = 100_000


def applies(sim) -> bool:
    """True for a forced run that `compiled_loop` would step with the fused ader3 predictor step."""
    from solver.schemes.ader import Ader

    scheme = sim.scheme
    if os.environ.get(ENV, "1") == "0" or sim.forcing is None or not isinstance(scheme, Ader):
        return False
    if not (scheme.fast and (scheme.order, scheme.shift) == (3, 1) and scheme.source_method == "predictor"):
        return False
    return type(scheme).advance_forced is Ader.advance_forced and compiled_loop.applies(sim)


def schedule(n: int, every: int, n_steps: int, frames: int) -> list[int]:
    """Steps before each of the next (at most) `frames` frames from step n: a frame every `every` steps
    and at the last step."""
    ks = []
    while n < n_steps and len(ks) < frames:
        k = min((n // every + 1) * every, n_steps) - n
        ks.append(k)
        n += k
    return ks


def frames(sim) -> Iterator[Frame]:
    """`Simulation.frames` for a run that `applies`."""
    from solver.schemes import ader3_frames_nb, ader3_source_nb

    st, stats, scheme = sim.statics, sim.stats, sim.scheme
    dt, limit, every, n_steps = sim.dt_star, scheme.cfl_limit, sim.every_steps, sim.n_steps
    n_spans, n_points = sim.scenario.line.n_spans, sim.s.size
    unloaded = np.zeros(max(n_spans - 1, 0), dtype=bool)
    start = time.perf_counter()
    solver_wall = 0.0
    T = sim.T0
    slack_since = track(stats, np.array([T]), 0, dt, None)
    stats.steps, stats.t_star = 0, 0.0
    solver_wall += time.perf_counter() - start
    if slack_since is not None:
        stats.slack_intervals_star.append([slack_since, 0.0])
    yield sim.frame(0, 0.0, T)
    if slack_since is not None:
        stats.slack_intervals_star.pop()
    start = time.perf_counter()
    head, tail, units = sim._frame_consts_cached()
    C, ds, rates, n_tension, tabs, ft, N, aero, prm = ader3_source_nb.static_args(scheme, dt, sim.forcing)
    pR, pL = scheme._node_powers
    cap = max(1, MAX_CELL_STEPS // (scheme.v.size * every))
    n = 0
    while n < n_steps:
        block, row0, free = sim._block_rows(n_spans, n_points, cap)
        ks = schedule(n, every, n_steps, free)
        F = len(ks)
        rows = slice(row0, row0 + F)
        cable, ends = block.cable_xyz[rows], block.string_end_xyz[rows]
        swing, pull, scal = block.string_swing_deg[rows], block.support_pull_N[rows], block.scalars[rows]
        acc = np.array([sim.work_star, sim.loss_star])
        Ts = np.empty(sum(ks))
        firsts = np.empty((F, max(n_spans - 1, 0)), dtype=np.int64)
        shape = scheme.v.shape + (3,)
        cv, cw = np.empty(shape), np.empty(shape)
        f_done, status, done = ader3_frames_nb.advance_frames(
            scheme.v, scheme.w, cv, cw, C, T, n, np.array(ks, dtype=np.int64), dt, ds, rates, st.S0, n_tension, limit,
            n_spans, tabs, ft, N, aero, prm, acc, pR, pL, head, tail, units, cable, ends, swing, pull, scal, Ts, firsts,
        )  # fmt: skip
        sim.work_star, sim.loss_star = float(acc[0]), float(acc[1])
        steps = sum(ks[:f_done]) + (done + (status == 2) if status else 0)
        if steps:
            scheme.t_star = (n + steps - 1) * dt + dt
            scheme._coef = (cv, cw)
        sim._row = row0 + f_done - 1
        o = 0
        for f in range(f_done):
            k = ks[f]
            slack_since = track(stats, Ts[o : o + k], n + 1, dt, slack_since)
            unloaded_events(stats, firsts[f], n, dt, unloaded)
            n += k
            o += k
            t_star = n * dt
            stats.steps, stats.t_star = n, t_star
            frame = Frame.of_row(block, row0 + f)
            solver_wall += time.perf_counter() - start
            if slack_since is not None:  # report the open interval up to now
                stats.slack_intervals_star.append([slack_since, t_star])
            yield frame
            if slack_since is not None:
                stats.slack_intervals_star.pop()
            start = time.perf_counter()
        if status:
            slack_since = track(stats, Ts[o : o + done], n + 1, dt, slack_since)
            unloaded_events(stats, firsts[f_done], n, dt, unloaded)
            stop(sim, status, n, done, float(Ts[o + done - 1]) if o + done else T)
        T = float(Ts[-1])
    if slack_since is not None:
        stats.slack_intervals_star.append([slack_since, n_steps * dt])
    stats.solver_wall_s = solver_wall + (time.perf_counter() - start)
