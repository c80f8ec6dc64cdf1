"""Re-choosing the time step during a run (issue 19): through slack phases, and where the tension outruns it.

A run's step is chosen at the start from the largest tension its energy allows (`Simulation._time_step`).
Two things change that during a run, and both loops (`solver.run.compiled_loop.batches`, the numpy
`Simulation._frames`) call these functions:

- **Slack.** While the cable is slack and when it snaps taut again the tension is a kink in time, and a
  scheme's step made energy there (bench/slack_energy.py: at CFL 0.9 upwind up to 2.7 %, ader2 89 % of
  the motion's energy; at CFL 0.3 upwind <= 0.8 %, ader2 <= 0.6 %). From the first slack step on (or from
  the start, for a cable released slack) a run goes on at c dt/ds <= the scheme's `slack_cfl`.
- **The tension outran the step** (c dt/ds above the scheme's limit): the step is cut until it is stable
  again, instead of stopping; the energy bound that chose it does not hold once a scheme made energy.

The step is divided by an integer m, and the step counters (`n`, `n_steps`, `every_steps`) multiplied by
it, so every output frame keeps its time and a line of several tension sections stays in lockstep. Each
change goes into `RunStats.step_changes` as (t*, new dt*, reason). A step cut more than MAX_CUT times in
all stops the run with StabilityError: the tension then grows without bound, which is no physics.
"""

from __future__ import annotations

import math

from solver.errors import StabilityError

#: Largest total division of a run's first time step.
MAX_CUT = 4096
#: After the tension outran the step, the new step keeps c dt/ds at most this share of the limit.
HEADROOM = 0.5


def rechoose(sim, n: int, m: int, why: str) -> int:
    """Divide sim's step by m at step n (t* = n dt); returns the step index of that time at the new step."""
    if m <= 1:
        return n
    t_star = n * sim.dt_star
    if sim.dt_first_star / (sim.dt_star / m) > MAX_CUT:
        T = sim.stats.tension_max_star
        raise StabilityError(
            f"the tension grows without bound ({T * sim.statics.T_ref:.5g} N at t = {sim.statics.seconds(t_star):.4g}"
            f" s) and the time step was cut {MAX_CUT} times: the scheme is unstable here; use --scheme modal"
        )
    sim.dt_star /= m
    sim.n_steps *= m
    sim.every_steps *= m
    sim.stats.step_changes.append((t_star, sim.dt_star, why))
    return n * m


def slack_factor(sim) -> int:
    """m that brings sim's step within the scheme's `slack_cfl` at the run's tension bound (1: it is)."""
    cfl = sim.cfl_max
    target = sim.scheme.slack_cfl
    return max(1, math.ceil(cfl / target - 1e-9)) if cfl > target else 1


def outran_factor(sim, T: float) -> int:
    """m that makes c dt/ds at the tension T at most HEADROOM x the scheme's limit."""
    c = math.sqrt(max(T, 0.0))
    cfl = c * sim.dt_star / sim.scheme.ds_min
    return max(2, math.ceil(cfl / (HEADROOM * sim.scheme.cfl_limit)))


def on_slack(sim, n: int) -> int:
    """The step from the first slack step n on (once: a cut step stays cut)."""
    m = slack_factor(sim)
    return rechoose(sim, n, m, f"slack: c dt/ds <= {sim.scheme.slack_cfl:g} through slack and snaps")


def on_outran(sim, n: int, T: float) -> int:
    """The step at step n where the tension T outran it."""
    N = T * sim.statics.T_ref
    m = outran_factor(sim, T)
    sim.tension_bound_star = max(sim.tension_bound_star, T)  # the bound did not hold: what a cut step keeps to
    return rechoose(sim, n, m, f"tension {N:.5g} N outran the step")
