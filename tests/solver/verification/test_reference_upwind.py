"""The upwind scheme's tension history converges to the independent sine-Galerkin reference.

thesis-8m, c dt/ds = 0.9 at the energy's tension bound, tension compared every dt* = 0.01.
Over t* in [0, 2] the max error is in the asymptotic first-order regime (measured orders 0.93 and
1.28 for 100 -> 200 -> 400 cells), so we assert orders in [0.75, 1.45] and that the first-order
Richardson extrapolation 2 T_2M - T_M lands much closer to the reference than T_2M: the reference
is the limit the upwind runs converge to, not merely a nearby curve.
Over t* in [0, 10] (slow test) the max-over-time error is still pre-asymptotic up to 800 cells
(measured orders 0.3-0.5: upwind's dissipation ~ ds k^2 damps the kinks' k^-3 modes by O(1) for
k up to ~ (20 ds)^-1/2, so the sharp features of T(t) are not yet in the linear regime), while the
time-averaged error already converges at first order (measured 0.99, 0.93); we assert the latter.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.verification.reference import reference_run

DT_OUT = 0.01


def upwind_history(cells: int, t_end: float) -> np.ndarray:
    """T* every DT_OUT for upwind at c dt/ds <= 0.9 (dt rounded down to divide DT_OUT)."""
    sc = load_scenario("thesis-8m").with_overrides(scheme="upwind", cells_per_span=cells, cfl=0.9, t_end_star=t_end)
    every = math.ceil(DT_OUT / Simulation(sc).dt_star - 1e-9)
    sim = Simulation(sc.with_overrides(dt_star=DT_OUT / every, every_steps=every))
    return np.array([f.tension_star for f in sim.frames()])


def grid(t_end: float) -> np.ndarray:
    return DT_OUT * np.arange(round(t_end / DT_OUT) + 1)


def test_upwind_converges_to_reference_at_first_order():
    t = grid(2.0)
    ref = reference_run(load_scenario("thesis-8m"), t, modes=64).tension_star
    T = {m: upwind_history(m, 2.0) for m in (100, 200, 400)}
    err = {m: np.max(np.abs(T[m] - ref)) for m in T}
    orders = [math.log2(err[100] / err[200]), math.log2(err[200] / err[400])]
    assert all(0.75 < p < 1.45 for p in orders), f"orders {orders}, errors {err}"
    richardson = 2.0 * T[200] - T[100]
    assert np.max(np.abs(richardson - ref)) < 0.25 * err[200]
    # the first-order error estimate from two resolutions brackets the true error of the finer one
    estimate = np.max(np.abs(T[100] - T[200]))
    assert 0.5 * estimate < err[200] < 1.5 * estimate


@pytest.mark.slow
def test_upwind_time_averaged_error_first_order_to_t10():
    t = grid(10.0)
    ref = reference_run(load_scenario("thesis-8m"), t, modes=128).tension_star
    T = {m: upwind_history(m, 10.0) for m in (200, 400, 800)}
    mean = {m: np.mean(np.abs(T[m] - ref)) for m in T}
    peak = {m: np.max(np.abs(T[m] - ref)) for m in T}
    orders = [math.log2(mean[200] / mean[400]), math.log2(mean[400] / mean[800])]
    assert all(0.75 < p < 1.3 for p in orders), f"time-averaged orders {orders}"
    assert peak[200] > peak[400] > peak[800]
    # the thesis-resolution error is a sizeable part of the swing (MODEL.md section 5: about a third)
    swing = ref.max() - ref.min()
    assert peak[200] / swing > 0.1
