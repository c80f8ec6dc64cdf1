"""The run loop of `Simulation.frames` for a scheme with compiled kernels.

Same steps, same frames, same statistics as the per-step loop in `simulation.py`, but the steps
between two frames run in one call of the scheme's compiled `advance` (unforced runs) or
`advance_forced` (wind and damping: the sources in the ADER predictor or by Strang splitting, with the
work and damping-loss accumulators; `schemes/ader_source_nb.py`), each with the tension law, the
stability check and the support pulls, and the per-step statistics (tension extremes, slack intervals,
unloaded supports) are taken afterwards from the returned tension history with numpy.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from solver.errors import SimulationError, StabilityError
from solver.run.frames import Frame
from solver.schemes.base import CableScheme

#: Forced runs: the methods that `advance_forced` replaces, by the scheme's `source_method`.
_FORCED_NEEDS = {"predictor": ("step", "step_forced"), "strang": ("step", "source_points", "add_at_points")}


def applies(sim) -> bool:
    """True when `frames(sim)` runs sim: numba kernels and a compiled loop that is the scheme's own (no
    subclass of the class defining it changed a method it replaces); for a forced run, an
    `advance_forced` for the scheme's source_method (the predictor only where `step_forced` exists)."""
    scheme = sim.scheme
    if not scheme.has_compiled_loop():
        return False
    if sim.forcing is None:
        return True
    needs = _FORCED_NEEDS.get(scheme.source_method)
    owner = next((k for k in type(scheme).__mro__ if "advance_forced" in vars(k)), None)
    if needs is None or owner is None:
        return False
    if scheme.source_method == "predictor" and owner.step_forced is CableScheme.step_forced:
        return False
    return all(getattr(type(scheme), name) is getattr(owner, name) for name in needs)


def track(stats, Ts: np.ndarray, n_first: int, dt: float, slack_since: float | None) -> float | None:
    """Update stats with the tensions Ts at steps n_first, n_first + 1, ...; returns the open slack start."""
    if Ts.size == 0:
        return slack_since
    values = Ts.tolist()  # a few steps a frame: Python's min/max beat numpy's reductions here
    lo = min(values)
    stats.tension_min_star = min(stats.tension_min_star, lo)
    stats.tension_max_star = max(stats.tension_max_star, max(values))
    if slack_since is None and lo > 0.0:  # taut throughout: nothing opens or closes
        return None
    slack = Ts <= 0.0
    before = np.array([slack_since is not None])
    for j in np.flatnonzero(np.diff(np.concatenate([before, slack]))):
        t = (n_first + int(j)) * dt
        if slack[j]:
            slack_since = t
        else:
            stats.slack_intervals_star.append([slack_since, t])
            slack_since = None
    return slack_since


def unloaded_events(stats, first: np.ndarray, n: int, dt: float, unloaded: np.ndarray) -> None:
    """Record the supports first pulling upwards in the steps after step n (first[s]: the index of that
    step, -1 none), each support once a run (unloaded)."""
    if first.size and max(first.tolist()) >= 0:
        for i, s in sorted((int(i), int(s)) for s, i in enumerate(first) if i >= 0 and not unloaded[s]):
            stats.unloaded_events.append(((n + i + 1) * dt, s + 1))
            unloaded[s] = True


def stop(sim, status: int, n: int, done: int, T: float) -> None:
    """Raise the error of a compiled advance from step n that stopped (status 1: unstable, 2: non-finite)
    after `done` good steps (T the tension after them), with the run statistics at the stop."""
    stats, dt, st = sim.stats, sim.dt_star, sim.statics
    t = (n + done) * dt
    stats.steps, stats.t_star = n + done, t
    if status == 1:
        c = np.sqrt(max(T, 0.0))
        limit, ds_min = sim.scheme.cfl_limit, sim.scheme.ds_min
        raise StabilityError(
            f"tension {T * st.T_ref:.5g} N at t = {st.seconds(t):.4g} s makes c dt/ds = "
            f"{c * dt / ds_min:.3g} > {limit:g}: reduce the time step"
        )
    raise SimulationError(f"non-finite tension at t = {st.seconds(t + dt):.4g} s (step {n + done + 1})")


def frames(sim) -> Iterator[Frame]:
    """`Simulation.frames` for a run that `applies`."""
    st, stats, scheme = sim.statics, sim.stats, sim.scheme
    dt, limit, every, n_steps = sim.dt_star, scheme.cfl_limit, sim.every_steps, sim.n_steps
    n_spans = sim.scenario.line.n_spans
    unloaded = np.zeros(max(n_spans - 1, 0), dtype=bool)
    start = time.perf_counter()
    solver_wall = 0.0
    T = sim.T0
    slack_since = track(stats, np.array([T]), 0, dt, None)
    n = 0
    while True:
        stats.steps, stats.t_star = n, n * dt
        if n % every == 0 or n == n_steps:
            solver_wall += time.perf_counter() - start
            if slack_since is not None:  # report the open interval up to now
                stats.slack_intervals_star.append([slack_since, n * dt])
            yield sim.frame(n, n * dt, T)
            if slack_since is not None:
                stats.slack_intervals_star.pop()
            start = time.perf_counter()
        if n == n_steps:
            break
        k = min((n // every + 1) * every, n_steps) - n
        if sim.forcing is None:
            Ts, first, status = scheme.advance(T, n, k, dt, st.S0, limit, n_spans)
        else:  # work and loss accumulate step by step in the kernel, as in the per-step loop
            acc = np.array([sim.work_star, sim.loss_star])
            Ts, first, status = scheme.advance_forced(T, n, k, dt, st.S0, limit, n_spans, sim.forcing, acc)
            sim.work_star, sim.loss_star = float(acc[0]), float(acc[1])
        done = Ts.size - (status == 2)
        slack_since = track(stats, Ts[:done], n + 1, dt, slack_since)
        unloaded_events(stats, first, n, dt, unloaded)
        if status != 0:
            T = float(Ts[-1]) if done else T
            stop(sim, status, n, done, T)
        n += k
        T = float(Ts[-1])
    if slack_since is not None:
        stats.slack_intervals_star.append([slack_since, n_steps * dt])
    stats.solver_wall_s = solver_wall + (time.perf_counter() - start)
