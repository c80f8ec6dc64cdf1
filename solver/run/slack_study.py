"""The slack starts of issue 19 and the energy measure on them: how much energy a scheme makes when a slack
cable snaps taut. Used by bench/slack_energy.py (the table) and tests/solver/run/test_slack_energy.py (the goal:
at most 1 % of the motion's energy, at every frame, for every scheme offered for slack starts)."""

from __future__ import annotations

import dataclasses

import numpy as np

from solver.run.simulation import Simulation
from solver.scenario import InitialShape, Scenario, load_scenario

#: The goal: the largest rise of E above E0 at any frame of a free run, as a share of E0 - E_static.
GOAL = 0.01


def cases() -> dict[str, Scenario]:
    """The thesis line's slack starts (MODEL.md section 4 and issue 19), free runs: name -> Scenario."""
    base = load_scenario("thesis-8m")

    def release(sc: Scenario, **shape) -> Scenario:
        return dataclasses.replace(sc, initial=tuple(InitialShape(**shape) for _ in sc.initial))

    def line(sc: Scenario, **kw) -> Scenario:
        return dataclasses.replace(sc, line=dataclasses.replace(sc.line, **kw))

    return {
        "straight chord": release(base, kind="factor", value=0.0),
        "above supports": release(base, kind="factor", value=-0.5),
        "thesis-6m": load_scenario("thesis-6m"),
        "thesis-15m": load_scenario("thesis-15m"),
        "EA x 10, 0.9": release(line(base, EA=10 * base.line.EA), kind="factor", value=0.9),
        "sag 20 m, 0.9": release(line(base, sag=20.0), kind="factor", value=0.9),
        "sag 40 m, 0.9": release(line(base, sag=40.0), kind="factor", value=0.9),
    }


def energy_rise(sc: Scenario, scheme: str, cells: int = 100, cfl: float = 0.9, t_end_star: float = 10.0):
    """(the largest (E - E0) / (E0 - E_static) over the frames of every step, the Simulation after its run)."""
    sc = sc.with_overrides(scheme=scheme, cells_per_span=cells, cfl=cfl, t_end_star=t_end_star, every_steps=1)
    sim = Simulation(sc)
    e = np.concatenate([b.energy_J for b in sim.batches()])
    return float((e.max() - e[0]) / (e[0] - sim.info().static_energy_J)), sim
