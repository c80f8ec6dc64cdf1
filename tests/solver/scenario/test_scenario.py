"""Initial shapes given three ways describe the same line."""

import numpy as np

from solver import Simulation, load_scenario
from solver.scenario import InitialShape


def test_min_sag_equals_factor():
    sc = load_scenario("thesis-8m")
    a = Simulation(sc)
    b = Simulation(type(sc)(**{**sc.__dict__, "initial": (InitialShape("factor", 8 / 9),) * 2}))
    assert a.T0 == b.T0 or abs(a.T0 - b.T0) < 1e-14


def test_profile_of_the_parabola_equals_factor():
    sc = load_scenario("thesis-8m")
    x = np.linspace(0, 320, 17)
    z = -8.0 * 4 * (x / 320) * (1 - x / 320)
    prof = InitialShape("profile", 1.0, tuple(x), tuple(z))
    a = Simulation(sc)
    b = Simulation(type(sc)(**{**sc.__dict__, "initial": (prof,) * 2}))
    assert abs(a.T0 - b.T0) < 1e-12
    fa, fb = next(a.frames()), next(b.frames())
    assert np.max(np.abs(fa.cable_xyz - fb.cable_xyz)) < 1e-9


def test_thesis_initial_tensions_match_model_table():
    # MODEL.md section 4's table of T*(0)
    expected = {
        "thesis-steady": 0.8220,
        "thesis-8m": 0.2624,
        "thesis-6m": -0.659,
        "thesis-15m": 5.563,
        "thesis-asym": -0.511,
    }
    for name, t0 in expected.items():
        sim = Simulation(load_scenario(name))
        assert abs(sim.T0 - t0) < 6e-4, name
