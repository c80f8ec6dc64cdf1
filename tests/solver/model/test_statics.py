"""Statics of the thesis line against MODEL.md section 1 (5-digit values given there)."""

import math

import pytest

from solver import LineParams, solve_statics
from solver.model.statics import unstretched_length


@pytest.fixture(scope="module")
def st():
    return solve_statics(LineParams(m=1.0, g=9.8, EA=2.156e7, span=320.0, sag=9.0, n_spans=2))


@pytest.mark.parametrize(
    "attr, expected",
    [
        ("L", 320.466),
        ("eps", 0.028084),
        ("mu", 0.82203),
        ("S0", -1.8446),
        ("omega_ref", 0.40691),
        ("T_ref", 17004.7),
        ("static_tension_N", 13978.0),
    ],
)
def test_thesis_line_statics(st, attr, expected):
    # MODEL.md gives 5 significant digits; require agreement to better than 4.
    assert getattr(st, attr) == pytest.approx(expected, rel=5e-5)


def test_time_scale(st):
    assert st.seconds(10.0) == pytest.approx(24.58, rel=1e-3)
    assert st.t_star(st.seconds(3.7)) == pytest.approx(3.7, rel=1e-14)


def test_quartic_root_and_closure(st):
    p = st.params
    alpha = p.m * p.g / (8 * p.EA * p.sag)
    L = st.L
    assert alpha * L**4 + L**2 - p.span * L - 8 / 3 * p.sag**2 == pytest.approx(0.0, abs=1e-8)
    # the stretched span closes: L + eps^2 L S0 = S (X(1) = S for one span)
    assert L + st.x_scale_m * st.S0 == pytest.approx(p.span, rel=1e-13)


def test_parabola_tension_is_close():
    # the inextensible parabola m g S^2 / (8 D) = 13938 N; elasticity adds ~0.3 %
    st = solve_statics(LineParams())
    parabola = 1.0 * 9.8 * 320.0**2 / (8 * 9.0)
    assert parabola == pytest.approx(13938, rel=1e-4)
    assert 1.0 < st.static_tension_N / parabola < 1.01


def test_stiffer_cable_approaches_inextensible_length():
    # EA -> infinity: the quartic becomes L^2 - S L - (8/3) D^2 = 0, the shallow parabola's length
    # S + 8 D^2 / (3 S) to leading order
    L = unstretched_length(LineParams(EA=1e15))
    assert L == pytest.approx((320 + math.sqrt(320**2 + 32 * 81 / 3)) / 2, rel=1e-9)
    assert L == pytest.approx(320 + 8 * 81 / (3 * 320), rel=1e-5)
    assert math.isfinite(L)
