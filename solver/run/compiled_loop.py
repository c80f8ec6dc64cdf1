"""The one compiled run loop: any scheme's steps between outputs and the output frames, in one call.

`run` is specialised by numba on the scheme's two compiled functions, passed in as arguments:

    step(state, prm, T, t, dt, w0, w1) -> (T* of the new state, work, loss)   one step, the tension law, and
                                          w at s = 0 and s = 1 of every row of the new state into w0, w1
    nodes(state, prm, t, vn, wn)          node values of v and w

(`state`: the scheme's arrays, updated in place; `prm`: its constants; both tuples of the scheme's choice,
built by `CableScheme.compiled`). Per step it checks stability (c dt/ds at most the scheme's limit; else
it returns and Python cuts the step, `solver.run.step_choice`), records T*, stops on a non-finite T* (and,
when asked, at the first slack step, where the step is cut too), and watches the support pulls
(`physics_nb.pull`); after the steps of each frame it builds the frame (`frame_nb.frame_arrays`) into the
arrays of a `FrameBatch`. Python (`batches`) then takes the run statistics of the whole batch from the
tension history with numpy.

Caching: numba cannot keep a function with dispatcher arguments in its disk cache across processes (the
index it rewrites holds the dispatcher types of earlier processes, whose objects are gone: numba issue
#2956), so `run` itself is not cached; each kind of step has a cached entry below (`ENTRIES`) that calls
`run` with its functions as globals, and so holds the specialised driver in its own cached code. An entry
is keyed on this file only: after editing a scheme's kernel, clear the caches (`solver/nb_cache.py`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
from numba import njit

from solver.errors import SimulationError
from solver.model.physics_nb import NONFINITE, OK, SLACK, UNSTABLE, pull, wave_speed
from solver.run import step_choice
from solver.run.batch import FrameBatch
from solver.run.frame_nb import frame_arrays
from solver.schemes import ader3_nb, ader3_source_nb, ader_lin_nb, ader_nb, ader_source_nb, modal_nb, upwind_nb

#: Cell-steps of one compiled call at most (at least one frame a call): a live viewer gets frames in
#: bursts of ~20-30 ms of compute.
MAX_CELL_STEPS = 100_000
#: Wall time of one compiled call at most, about [s] (budgeted from the previous call's steps per second):
#: Ctrl-C and SIGTERM are handled between calls, so a run stops within about this (the issue asks 0.2 s).
CALL_S = 0.1


@njit
def run(
    step, nodes, state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc
):  # noqa: E501  # pragma: no cover
    """Frames after ks[0], ks[0] + ks[1], ... steps from step n0 (T the tension there; ks[0] = 0 gives the
    frame of the current state). Frame f goes into row f of out = (cable, string ends, swing, pull,
    scalars) (`FrameBatch` arrays); an entry -k of ks does k steps and builds no frame (its row is left as it
    was). Ts gets T* after every step, first[k] the index in Ts of the first step
    after which support k + 1 pulls upwards (left alone if already >= 0); acc = [work, loss] accumulated.
    Returns (frames built, status, steps done, T*): status UNSTABLE stops before a step whose
    c dt/ds > limit, NONFINITE after a step whose T* is not finite (the last entry of Ts), SLACK (only with
    stop_slack) after the first step whose T* <= 0."""
    cable, string_end, swing, pull_N, towers, scal = out
    N, forced, s = head[0], head[1], head[5]
    rows = 2 * N if forced else N
    vn = np.empty((rows, s.size))
    wn = np.empty((rows, s.size))
    w0 = np.empty(rows)
    w1 = np.empty(rows)
    n = n0
    o = 0
    for f in range(ks.size):
        ghost = ks[f] < 0  # -k: k steps and no frame (a call cut short of the next frame: `batches`)
        for _ in range(-ks[f] if ghost else ks[f]):
            if wave_speed(T) * dt / ds_min > limit * (1.0 + 1e-12):
                return f, UNSTABLE, o, T
            T, work, loss = step(state, prm, T, n * dt, dt, w0, w1)
            acc[0] += work
            acc[1] += loss
            Ts[o] = T
            o += 1
            n += 1
            if not math.isfinite(T):
                return f, NONFINITE, o, T
            if stop_slack and T <= 0.0:
                return f, SLACK, o, T
            if n_pull > 1:
                for k in range(n_pull - 1):
                    if first[k] < 0 and pull(T, w1[k], w0[k + 1]) < 0.0:
                        first[k] = o - 1
        if ghost:
            continue
        nodes(state, prm, n * dt, vn, wn)
        frame_arrays(vn, wn, T, n * dt, acc[0], acc[1], n, head, tail, units, cable[f], string_end[f], swing[f],
                     pull_N[f], towers[f], scal[f])  # fmt: skip
    return ks.size, OK, o, T


# -- the cached entries, one per kind of step: run(step, nodes, ...) with the scheme's functions -----------------
@njit(cache=True)
def _upwind(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(upwind_nb.run_step, upwind_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min, limit, stop_slack,
               n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _upwind_forced(
    state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc
):  # noqa: E501  # pragma: no cover
    return run(upwind_nb.run_step_forced, upwind_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min,
               limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _ader(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(ader_nb.run_step, ader_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull,
               head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _ader_forced(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(ader_source_nb.run_step, ader_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min, limit, stop_slack,
               n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _ader_lin(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(ader_lin_nb.run_step, ader_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min,
               limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _ader3(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(ader3_nb.run_step, ader_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min, limit, stop_slack,
               n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _ader3_forced(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(ader3_source_nb.run_step, ader_nb.run_nodes, state, prm, T, n0, ks,
               dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


@njit(cache=True)
def _modal(state, prm, T, n0, ks, dt, ds_min, limit, stop_slack, n_pull, head, tail, units, out, Ts, first, acc):  # noqa: E501  # pragma: no cover
    return run(modal_nb.run_step, modal_nb.run_nodes, state, prm, T, n0, ks, dt, ds_min, limit, stop_slack,
               n_pull, head, tail, units, out, Ts, first, acc)  # fmt: skip


#: (step, nodes) of a scheme's kernel -> its cached entry.
ENTRIES = {
    (upwind_nb.run_step, upwind_nb.run_nodes): _upwind,
    (upwind_nb.run_step_forced, upwind_nb.run_nodes): _upwind_forced,
    (ader_nb.run_step, ader_nb.run_nodes): _ader,
    (ader_source_nb.run_step, ader_nb.run_nodes): _ader_forced,
    (ader_lin_nb.run_step, ader_nb.run_nodes): _ader_lin,
    (ader3_nb.run_step, ader_nb.run_nodes): _ader3,
    (ader3_source_nb.run_step, ader_nb.run_nodes): _ader3_forced,
    (modal_nb.run_step, modal_nb.run_nodes): _modal,
}


def run_kernel(kernel: tuple, *args):
    """`run` of a kernel (step, nodes, state, prm) with the other arguments of `run`, through its cached
    entry (any other functions: `run` compiled in this process)."""
    step, nodes, state, prm = kernel
    entry = ENTRIES.get((step, nodes))
    if entry is None:
        return run(step, nodes, state, prm, *args)
    return entry(state, prm, *args)


def schedule(n: int, every: int, n_steps: int, frames: int, start: bool = False) -> list[int]:
    """Steps before each of the next (at most) `frames` frames from step n: a frame every `every` steps
    and at the last step; with start, first the frame of step n itself (0 steps)."""
    ks = [0] if start else []
    while n < n_steps and len(ks) < frames:
        k = min((n // every + 1) * every, n_steps) - n
        ks.append(k)
        n += k
    return ks


def track(stats, Ts: np.ndarray, n_first: int, dt: float, slack_since: float | None) -> float | None:
    """Update stats with the tensions Ts at steps n_first, n_first + 1, ...; returns the open slack start."""
    if Ts.size == 0:
        return slack_since
    stats.tension_min_star = min(stats.tension_min_star, float(Ts.min()))
    stats.tension_max_star = max(stats.tension_max_star, float(Ts.max()))
    slack = Ts <= 0.0
    if slack_since is None and not slack.any():  # taut throughout: nothing opens or closes
        return None
    before = np.array([slack_since is not None])
    for j in np.flatnonzero(np.diff(np.concatenate([before, slack]))):
        t = (n_first + int(j)) * dt
        if slack[j]:
            slack_since = t
        else:
            stats.slack_intervals_star.append([slack_since, t])
            slack_since = None
    return slack_since


def stop(sim, n: int) -> None:
    """Raise the error of a run whose step n made T* non-finite, with the run statistics at the stop (the
    step n not counted)."""
    sim.stats.steps -= 1
    sim.stats.t_star = (n - 1) * sim.dt_star
    raise SimulationError(f"non-finite tension at t = {sim.statics.seconds(n * sim.dt_star):.4g} s (step {n})")


def kernel(sim) -> tuple | None:
    """The scheme's compiled functions and arrays for `run` (`CableScheme.compiled`), or None where the run
    steps in Python (numpy kernels, a subclass that changed a step, a run with the twist: `solver.run.twist_run`)."""
    if getattr(sim, "twist", None) is not None:
        return None
    return sim.scheme.compiled(sim.forcing, sim.dt_star, sim.statics.S0)


def _within(ks: list[int], budget: int) -> list[int]:
    """The first frames of ks whose steps add up to at most `budget` (at least one frame)."""
    total = 0
    for i, k in enumerate(ks):
        total += k
        if total > budget and i:
            return ks[:i]
    return ks


def batches(sim, kernel, size: int) -> Iterator[FrameBatch]:
    """`Simulation.batches` for a run with compiled kernels: kernel = (step, nodes, state, prm)
    (`CableScheme.compiled`). Batches of at most `size` frames and `MAX_CELL_STEPS` cell-steps (at least
    one frame); the generator runs one batch ahead of its consumer.

    Signals: Python handles Ctrl-C and SIGTERM only between compiled calls, so a call does at most the
    steps that took about CALL_S of wall time in the call before (from MAX_CELL_STEPS cell-steps at the
    first). Where the next frame is further than that, the call stops short of it (ks = [-budget]: steps
    and no frame) and the next call goes on from there: the steps, and so every frame and statistic, are
    those of an uncut run."""
    stats, scheme = sim.stats, sim.scheme
    limit = scheme.cfl_limit
    n_spans, n_points = sim.scenario.line.n_spans, sim.s.size
    head, tail, units = sim._frame_constants()
    pivots = sim.geometry.tower_top[1:-1]
    unloaded = np.zeros(max(n_spans - 1, 0), dtype=bool)
    cells = scheme.v.size if hasattr(scheme, "v") else scheme.z.size
    budget = max(1, MAX_CELL_STEPS // cells)  # steps a call: then from the last call's steps per second
    ghost_rows: FrameBatch | None = None
    T, n, solver_wall = sim.T0, 0, 0.0
    slack_since = track(stats, np.array([T]), 0, sim.dt_star, None)
    cap = max(1, MAX_CELL_STEPS // cells // sim.every_steps)
    ks = schedule(0, sim.every_steps, sim.n_steps, min(size, cap), start=True)
    while ks:
        dt = sim.dt_star  # `step_choice` may cut it between calls
        stop_slack = step_choice.slack_factor(sim) > 1
        ks = sim.sheddings.cut([-budget] if ks[0] > budget else _within(ks, budget), n)  # stop at a shedding
        n_frames = sum(k >= 0 for k in ks)
        ghost = n_frames == 0
        if ghost:
            if ghost_rows is None:  # no frame is built into it
                ghost_rows = FrameBatch.empty(0, n_spans, n_points, n_spans - 1, pivots)
            batch = ghost_rows
        else:
            batch = FrameBatch.empty(n_frames, n_spans, n_points, n_spans - 1, pivots)
        Ts = np.empty(sum(map(abs, ks)))
        first = np.full(max(n_spans - 1, 0), -1, dtype=np.int64)
        acc = np.array([sim.work_star, sim.loss_star])
        out = (batch.cable_xyz, batch.string_end_xyz, batch.string_swing_deg, batch.support_pull_N, batch.tower_load_N,
               batch.scalars)  # fmt: skip
        start = time.perf_counter()
        ks_arr = np.array(ks, dtype=np.int64)
        f_done, status, done, T_end = run_kernel(kernel, T, n, ks_arr, dt, scheme.ds_min, limit, stop_slack, n_spans,
                                                 head, tail, units, out, Ts, first, acc)  # fmt: skip
        elapsed = time.perf_counter() - start
        solver_wall += elapsed
        if done:  # the steps that take CALL_S at this call's rate (at most 4x more: a first call may compile)
            budget = max(1, min(4 * budget, round(done * CALL_S / elapsed) if elapsed > 0 else 4 * budget))
        scheme.after_run((n + done) * dt)
        sim.work_star, sim.loss_star = float(acc[0]), float(acc[1])
        good = done - (status == NONFINITE)
        slack_since = track(stats, Ts[:good], n + 1, dt, slack_since)
        for k in np.flatnonzero((first >= 0) & ~unloaded):
            stats.unloaded_events.append(((n + int(first[k]) + 1) * dt, int(k) + 1))
        unloaded |= first >= 0
        stats.unloaded_events.sort()
        n += done
        stats.steps, stats.t_star = stats.steps + done, n * dt
        if f_done and not ghost:
            stats.solver_wall_s = solver_wall
            if slack_since is not None:  # report the open interval up to now
                stats.slack_intervals_star.append([slack_since, n * dt])
            yield batch if f_done >= n_frames else batch.slice(0, f_done)
            if slack_since is not None:
                stats.slack_intervals_star.pop()
        T = T_end
        due = False  # SLACK returns after a step, before its frame: build that frame first if one was due
        if status in (UNSTABLE, SLACK):  # cut the step and go on (`step_choice`): the kernel is built for a step
            due = status == SLACK and (n % sim.every_steps == 0 or n == sim.n_steps)
            n = step_choice.on_outran(sim, n, T) if status == UNSTABLE else step_choice.on_slack(sim, n)
            kernel = sim.scheme.compiled(sim.forcing, sim.dt_star, sim.statics.S0)
        elif status != OK:
            stop(sim, n)
        if sim.sheddings.due(n):  # ice falls off between two steps (`solver.run.shedding_run`)
            n = sim.sheddings.apply(n, T)
            kernel = sim.scheme.compiled(sim.forcing, sim.dt_star, sim.statics.S0)
            head, tail, units = sim._frame_constants()
        cap = max(1, MAX_CELL_STEPS // cells // sim.every_steps)
        ks = schedule(n, sim.every_steps, sim.n_steps, min(size, cap), start=due)
    if slack_since is not None:
        stats.slack_intervals_star.append([slack_since, sim.n_steps * sim.dt_star])
    stats.solver_wall_s = solver_wall
