"""ADER on the thesis's linear study (section 5.1) and every registered scheme on a bounded linear problem."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import schemes
from solver.schemes.ader import Ader
from solver.verification import linear_study as ls


def _ader_classes() -> list[type[Ader]]:
    return [schemes.get(n) for n in schemes.names() if issubclass(schemes.get(n), Ader)]


@pytest.mark.parametrize("cls", _ader_classes(), ids=lambda c: c.name)
def test_periodic_order_on_cfl_diagonal(cls):
    """Thesis 5.1: halving ds and dt at CFL 0.8 divides both errors by about 2^m."""
    e1 = ls.run_entry(cls.order, cls.shift, 0.1, 0.04)
    e2 = ls.run_entry(cls.order, cls.shift, 0.05, 0.02)
    assert not e1.unstable and not e2.unstable
    for a, b in ((e1.l2, e2.l2), (e1.linf, e2.linf)):
        assert math.log2(a / b) > cls.order - 0.15


def test_registered_fixed_stencils_are_stable_for_all_courant_numbers():
    """The cable's c dt/ds moves in (0, 1]: every registered stencil must be von Neumann stable there."""
    for cls in _ader_classes():
        if cls.shift is None:
            continue
        for nu in (0.05, 0.3, 0.8, 1.0):
            assert ls.spectral_radius(cls.order, cls.shift, 20, nu * 0.1 / 2.0) <= 1.0 + 1e-10, (cls.name, nu)


def test_one_sided_third_order_stencils_unstable_and_reported():
    """m = 3 with r = 0 or 2 (thesis Tables 5.3, 5.5) amplifies some mode even at CFL 0.8; CFL > 1 is unstable."""
    for r in (0, 2):
        assert ls.spectral_radius(3, r, 20, 0.04) > 1.01
        assert ls.run_entry(3, r, 0.1, 0.04).unstable
    assert ls.spectral_radius(3, 1, 20, 0.04) <= 1.0 + 1e-10
    assert ls.run_entry(3, 1, 0.1, 0.08).unstable  # c dt/ds = 1.6


def test_exact_averages_are_averages():
    v, w = ls.exact_averages(8)
    s = np.linspace(0.0, 2.0, 8001)
    fine = np.sin(np.pi * s[:-1] + np.pi * 0.5 * (s[1] - s[0]))
    assert np.allclose(v, fine.reshape(8, -1).mean(axis=1), atol=1e-7)
    assert abs(np.sum(w)) < 1e-12


def _standing_wave_error(name: str, cells: int) -> float:
    """Y* = sin(pi s) cos(2 pi t) / pi with T* = 4 and v = 0 at both ends (mu = 0), to t = 1/2; max error of
    the node values of v and w through the CableScheme interface (init_state, step, nodes)."""
    scheme = schemes.get(name)(1, cells, 0.0)
    scheme.tension_law = False  # T* = 4 is given here, not the cable's tension law
    s = np.linspace(0.0, 1.0, cells + 1)[None, :]
    scheme.init_state(np.sin(np.pi * s) / np.pi, np.zeros_like(s))
    steps = round(0.5 / (0.8 / cells / 2.0))
    dt = 0.5 / steps
    for n in range(steps):
        scheme.step(4.0, n * dt, dt)
    v, w = scheme.nodes()
    return max(np.max(np.abs(v)), np.max(np.abs(w + np.cos(np.pi * s))))


EXPECTED_ORDER = {"upwind": 1}


@pytest.mark.parametrize("name", [n for n in schemes.names() if n == "upwind" or issubclass(schemes.get(n), Ader)])
def test_every_scheme_order_with_span_ends(name):
    """Bounded linear problem: the characteristic span ends keep the interior order."""
    order = EXPECTED_ORDER.get(name) or schemes.get(name).order
    cells = (20, 40) if order < 5 else (10, 20)
    e1, e2 = (_standing_wave_error(name, c) for c in cells)
    assert math.log2(e1 / e2) > order - 0.35, (e1, e2)
