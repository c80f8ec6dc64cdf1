"""The run loop of `Simulation.frames` for a scheme with compiled kernels (unforced runs).

Same steps, same frames, same statistics as the per-step loop in `simulation.py`, but the steps
between two frames run in one call of the scheme's compiled `advance` (step, tension law, stability
check and support pulls), and the per-step statistics (tension extremes, slack intervals, unloaded
supports) are taken afterwards from the returned tension history with numpy.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from .errors import SimulationError, StabilityError
from .frames import Frame


def track(stats, Ts: np.ndarray, n_first: int, dt: float, slack_since: float | None) -> float | None:
    """Update stats with the tensions Ts at steps n_first, n_first + 1, ...; returns the open slack start."""
    if Ts.size == 0:
        return slack_since
    lo = float(Ts.min())
    stats.tension_min_star = min(stats.tension_min_star, lo)
    stats.tension_max_star = max(stats.tension_max_star, float(Ts.max()))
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


def frames(sim) -> Iterator[Frame]:
    """`Simulation.frames` for `sim.scheme.kernels == "numba"` and no forcing."""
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
        Ts, first, status = scheme.advance(T, n, k, dt, st.S0, limit, n_spans)
        done = Ts.size - (status == 2)
        slack_since = track(stats, Ts[:done], n + 1, dt, slack_since)
        if first.size and first.max() >= 0:
            for i, s in sorted((int(i), int(s)) for s, i in enumerate(first) if i >= 0 and not unloaded[s]):
                stats.unloaded_events.append(((n + i + 1) * dt, s + 1))
                unloaded[s] = True
        if status == 1:
            T = float(Ts[-1]) if done else T
            t = (n + done) * dt
            stats.steps, stats.t_star = n + done, t
            c = np.sqrt(max(T, 0.0))
            raise StabilityError(
                f"tension {T * st.T_ref:.5g} N at t = {st.seconds(t):.4g} s makes c dt/ds = "
                f"{c * dt / sim.ds:.3g} > {limit:g}: reduce the time step"
            )
        if status == 2:
            t = (n + done) * dt
            stats.steps, stats.t_star = n + done, t
            raise SimulationError(f"non-finite tension at t = {st.seconds(t + dt):.4g} s (step {n + done + 1})")
        n += k
        T = float(Ts[-1])
    if slack_since is not None:
        stats.slack_intervals_star.append([slack_since, n_steps * dt])
    stats.solver_wall_s = solver_wall + (time.perf_counter() - start)
