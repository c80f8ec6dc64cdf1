"""Forced runs keep the ADER order m: the wind and damping sources sit in the space-time predictor
(solver/schemes/ader_source.py); the Strang splitting kept as `source_method = "strang"` is second order.

Self-convergence at a fixed Courant number (dt* = 0.4 / cells) on 16, 32, 64, 128 cells, from the static
state under wind plus a smooth two-loop perturbation, with strong damping (ratio 0.9 at 1 Hz) so that the
sources' coupling error is not hidden under the transport error. The displacement is taken from the
scheme's cell averages of w (Y*(s_j) = ds sum_{i<j} wbar_i, exact), not from the frames' trapezoid rule;
the tension history over t* >= 0.2 (the start-up transient of the corners, where the initial data meet
v = b t* only to low order, converges at about 2.5 - 3 for every m; bench/forced_orders.py shows both).
"""

import numpy as np
import pytest

from solver import Simulation
from solver.scenario import parse_scenario

CELLS = (16, 32, 64, 128)


def run(scheme: str, cells: int, method: str) -> tuple[np.ndarray, np.ndarray]:
    """(T* at t* = k / 40, k = 0..32; (Y*, Z*) at s = j / 16 at t* = 0.8)."""
    doc = {
        "line": {"n_spans": 1, "diameter_m": 0.04},
        "initial": {"perturb_z_m": 0.3, "perturb_y_m": 0.1, "perturb_loops": 2},
        "numerics": {"scheme": scheme, "cells_per_span": cells, "dt_star": 0.4 / cells},
        "run": {"t_end_star": 0.8, "every_steps": cells // 16},
        "wind": {"speed_m_s": 15.0, "alpha0_deg": 40.0},
        "damping": {"ratio": 0.9, "frequency_hz": 1.0},
    }
    sim = Simulation(parse_scenario(doc, "forced-order"))
    sim.scheme.source_method = method
    T = np.array([f.tension_star for f in sim.frames()])
    Y = np.zeros((sim.scheme.w.shape[0], cells + 1))
    Y[:, 1:] = np.cumsum(sim.scheme.w, axis=1) * sim.scheme.ds
    return T, Y[:, :: cells // 16]


def observed_orders(scheme: str, method: str) -> tuple[float, float]:
    """Orders (tension history for t* >= 0.2, displacement) from the three finest grids."""
    res = [run(scheme, n, method) for n in CELLS]
    out = []
    for i, first in ((0, 8), (1, 0)):
        d = [np.max(np.abs(res[k][i][first:] - res[k + 1][i][first:])) for k in range(len(res) - 1)]
        out.append(float(np.log2(d[-2] / d[-1])))
    return out[0], out[1]


@pytest.mark.parametrize("scheme, m", [("ader3", 3), ("ader4", 4)])
def test_sources_in_the_predictor_keep_the_order(scheme, m):
    order_T, order_Y = observed_orders(scheme, "predictor")
    assert order_Y >= m - 0.5, (order_T, order_Y)
    assert order_T >= m - 0.5, (order_T, order_Y)


def test_strang_splitting_is_second_order_on_the_same_case():
    """The same measurement sees the splitting's order 2: the case does resolve the sources' coupling."""
    order_T, order_Y = observed_orders("ader4", "strang")
    assert 1.5 < order_Y < 2.5 and 1.5 < order_T < 2.5, (order_T, order_Y)


def test_predictor_and_strang_agree_to_the_splitting_error():
    """Both treatments solve the same equations: their difference shrinks at (at least) second order."""
    d = [np.max(np.abs(run("ader3", n, "predictor")[1] - run("ader3", n, "strang")[1])) for n in (32, 64)]
    assert d[1] < d[0] / 3.5
