"""Every registered scheme's observed order on the cable (thesis-8m), against the sine-Galerkin reference.

t* in [0, 2], c dt/ds = 0.8 x the scheme's limit, max tension error sampled every dt* = 0.01, grids of
80 and 160 cells per span (the modal scheme 40 and 80: its errors are ~100x smaller and must stay
well above the reference's own truncation error). The released shape is not compatible with the
equation at the supports, so kinks run in from them; a scheme of design order p then shows about
p for p <= 2 and 3p/(p+1) for p > 2 (2.25, 2.4, 2.5 for p = 3, 4, 5; 3 for the modal scheme), never
more than 3 (gallop_viz/verify_cable.py explains the estimate). Measured here: ader2 2.19,
ader2-eno 1.86, ader3 2.16, ader3-eno 2.25, ader4 2.94, ader5 2.96, modal 2.84, upwind 1.29 (the
finer pair is still approaching the asymptote from above for p >= 4). We assert each order is at
least the estimate minus 0.45 and below 3.6 (the kinks cap every scheme's order near 3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import Simulation, load_scenario, schemes
from solver.verification.reference import reference_run

DT_OUT = 0.01
T_END = 2.0
#: Design orders of the schemes that do not carry an `order` attribute.
DESIGN = {"upwind": 1.0, "modal": math.inf}


def expected_order(name: str) -> float:
    p = float(DESIGN.get(name, getattr(schemes.get(name), "order", 1)))
    if math.isinf(p):
        return 3.0
    return p if p <= 2 else 3.0 * p / (p + 1.0)


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    t = DT_OUT * np.arange(round(T_END / DT_OUT) + 1)
    return reference_run(load_scenario("thesis-8m"), t, modes=256).tension_star


def history(name: str, cells: int) -> np.ndarray:
    sc = load_scenario("thesis-8m").with_overrides(
        scheme=name, cells_per_span=cells, cfl=0.8 * schemes.get(name).cfl_limit, t_end_star=T_END
    )
    every = math.ceil(DT_OUT / Simulation(sc).dt_star - 1e-9)
    sim = Simulation(sc.with_overrides(dt_star=DT_OUT / every, every_steps=every))
    return np.array([f.tension_star for f in sim.frames()])


@pytest.mark.parametrize("name", schemes.names())
def test_cable_order_against_reference(name, reference):
    coarse, fine = (40, 80) if name == "modal" else (80, 160)
    errs = [np.max(np.abs(history(name, m) - reference)) for m in (coarse, fine)]
    order = math.log2(errs[0] / errs[1])
    expect = expected_order(name)
    assert expect - 0.45 <= order < 3.6, f"{name}: order {order:.2f}, estimate {expect:.2f}, errors {errs}"
