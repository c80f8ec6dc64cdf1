"""The per-step run loop in Python (`Simulation._frames`): the numpy kernels (the reference, `GALLOP_KERNELS=numpy`)
or a scheme without a compiled step. The compiled driver (`solver.run.compiled_loop`) does the same steps, checks
and statistics; both cut the step alike (`solver.run.step_choice`)."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np

from solver.errors import SimulationError
from solver.model import cable as model
from solver.run import step_choice
from solver.run.frames import Frame

#: What a coupled loop yields after each step (`frames(sim, coupled=True)`): the caller may change the state
#: (the spacers' kicks, `solver.run.spacers`) before the loop goes on.
STEPPED = None


def frames(sim, coupled: bool = False) -> Iterator[Frame | None]:
    """Step sim to its end time, yielding a frame at step 0, every `every_steps` steps and at the last step; with
    `coupled`, also STEPPED after each step (before the frame of its end), and a step that would be cut (slack,
    a tension that outran it: `step_choice`) raises SimulationError: coupled runs keep one step sequence."""
    st, stats, scheme = sim.statics, sim.stats, sim.scheme
    S0, dt, limit = st.S0, sim.dt_star, scheme.cfl_limit
    start = time.perf_counter()
    solver_wall = 0.0
    slack_since: float | None = None
    unloaded = np.zeros(sim.scenario.line.n_spans - 1, dtype=bool)
    T = sim.T0
    n = 0
    while True:
        t = n * dt
        stats.t_star = t
        stats.tension_min_star = min(stats.tension_min_star, T)
        stats.tension_max_star = max(stats.tension_max_star, T)
        if T <= 0.0 and slack_since is None:
            slack_since = t
        elif T > 0.0 and slack_since is not None:
            stats.slack_intervals_star.append([slack_since, t])
            slack_since = None
        if n % sim.every_steps == 0 or n == sim.n_steps:
            solver_wall += time.perf_counter() - start
            if slack_since is not None:  # report the open interval up to now
                stats.slack_intervals_star.append([slack_since, t])
            yield sim.frame(n, t, T)
            if slack_since is not None:
                stats.slack_intervals_star.pop()
            start = time.perf_counter()
        if n == sim.n_steps:
            break
        if sim.sheddings.due(n):  # ice falls off between two steps (`solver.run.shedding_run`)
            n, dt = sim.sheddings.apply(n, T, may_cut=not coupled), sim.dt_star
        while model.wave_speed(T) * dt / scheme.ds_min > limit * (1.0 + 1e-12):  # the tension outran the step
            _no_cut(coupled, sim, n, "the tension outran the time step")
            n, dt = step_choice.on_outran(sim, n, T), sim.dt_star
        if sim.forcing is None:
            scheme.step(T, t, dt)
            T = model.tension_star(S0, scheme.w2_per_span(), sim.Lambda)
        elif sim.twist is not None:  # twist and cable by Strang splitting (solver.run.twist_run)
            sim.twist.step(t, dt, T)
            T = sim._tension()
        elif scheme.source_method == "predictor":  # sources inside the step (schemes/ader_source.py)
            work, loss = scheme.step_forced(T, t, dt, sim.forcing)
            sim.work_star += work
            sim.loss_star += loss
            T = sim._tension()
        else:  # Strang splitting (solver.model.forcing): half source, transport, half source
            sim._kick(t, 0.5 * dt)
            scheme.step(T, t, dt)
            sim._kick(t + dt, 0.5 * dt)
            T = sim._tension()
        if not math.isfinite(T):
            raise SimulationError(f"non-finite tension at t = {st.seconds(t + dt):.4g} s (step {n + 1})")
        stats.steps += 1
        if sim.scenario.line.n_spans > 1:
            w0, w1 = scheme.end_slopes()
            pull = max(T, 0.0) * (w1[: sim.scenario.line.n_spans - 1] - w0[1 : sim.scenario.line.n_spans])
            new = (pull < 0.0) & ~unloaded
            for k in np.flatnonzero(new):
                stats.unloaded_events.append((t + dt, int(k) + 1))
            unloaded |= new
        n += 1
        if coupled:
            yield STEPPED
        if T <= 0.0 and step_choice.slack_factor(sim) > 1:
            _no_cut(coupled, sim, n, "the cable went slack")
            n, dt = step_choice.on_slack(sim, n), sim.dt_star
    if slack_since is not None:
        stats.slack_intervals_star.append([slack_since, sim.n_steps * dt])
    stats.solver_wall_s = solver_wall + (time.perf_counter() - start)


def _no_cut(coupled: bool, sim, n: int, why: str) -> None:
    if coupled:
        t = sim.statics.seconds(n * sim.dt_star)
        raise SimulationError(
            f"{why} at t = {t:.4g} s, and a run of conductors joined by spacers keeps one time step: give a "
            "smaller cfl or dt_s"
        )
