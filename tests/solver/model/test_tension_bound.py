"""The energy bound on the tension (`cable.tension_bound_star`), solved in closed form, against a root
bracketed and found by scipy's brentq, and as the largest root of its own equation."""

import math

import numpy as np
from scipy.optimize import brentq

from solver.model.cable import tension_bound_star


def _f(T, E, n, mu, S0):
    Tp = max(T, 0.0)
    return 0.5 * Tp * Tp - (8.0 * mu / math.pi) * math.sqrt(2.0 * max(T - S0, 0.0)) - E / n


def test_bound_equals_the_bracketed_root_on_physical_lines():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        mu = rng.uniform(0.05, 2.6)  # S0 = mu - 8/3 < 0 on every line the model admits here
        S0, n, T0 = mu - 8.0 / 3.0, int(rng.integers(1, 12)), rng.uniform(0.0, 20.0)
        E = n * (0.5 * T0 * T0 + rng.uniform(0.0, 300.0))  # at least the state's own share
        lo = max(T0, 0.0)
        if _f(lo, E, n, mu, S0) > 0.0:
            continue
        hi = 2.0 * (lo + 1.0)
        while _f(hi, E, n, mu, S0) < 0.0:
            hi *= 2.0
        ref = brentq(_f, lo, hi, args=(E, n, mu, S0), xtol=1e-14, rtol=1e-15)
        got = tension_bound_star(E, T0, n, mu, S0)
        assert abs(got - ref) <= 1e-11 * max(1.0, ref)


def test_bound_is_the_largest_root_and_a_state_above_it_is_its_own_bound():
    # S0 > 0 (mu > 8/3): the equation has roots below and above S0; the bound is the largest
    mu, n, T0, E = 4.62, 5, 0.0, 5 * 3.95
    S0 = mu - 8.0 / 3.0
    T = tension_bound_star(E, T0, n, mu, S0)
    assert abs(_f(T, E, n, mu, S0)) < 1e-9
    assert all(_f(x, E, n, mu, S0) > 0.0 for x in np.linspace(T + 1e-6, T + 50.0, 200))
    assert tension_bound_star(-20.0, 3.0, 2, 0.8, 0.8 - 8.0 / 3.0) == 3.0  # f(T0) > 0: T0 itself
    lengths = np.array([1.0, 1.2, 0.8])
    Tl = tension_bound_star(40.0, 1.0, 3, 0.8, 0.8 - 8.0 / 3.0, lengths)
    k = 8.0 * 0.8 / math.pi * math.sqrt(np.sum(lengths**3) / np.sum(lengths))
    assert abs(0.5 * Tl * Tl - k * math.sqrt(2.0 * (Tl - 0.8 + 8.0 / 3.0)) - 40.0 / lengths.sum()) < 1e-9
