"""The elastic catenary (`solver.model.catenary`) against independent forms, and the reduced model's
static tension against it at the figures the issue's verifier computed."""

import math
from dataclasses import replace

import pytest
from scipy.optimize import brentq

from solver.model.catenary import elastic_catenary, statics_error
from solver.model.statics import LineParams, solve_statics


def test_inextensible_limit_is_the_common_catenary():
    S, D, w = 320.0, 9.0, 9.8
    # a (cosh(S / 2a) - 1) = D for the catenary parameter a = H / w
    a = brentq(lambda a: a * (math.cosh(S / (2.0 * a)) - 1.0) - D, 100.0, 1e5, xtol=1e-12)
    cat = elastic_catenary(S, D, 1e18, w)
    assert cat.H_N == pytest.approx(w * a, rel=1e-10)
    assert cat.unstretched_m == pytest.approx(2.0 * a * math.sinh(S / (2.0 * a)), rel=1e-10)


def test_span_and_sag_equations_hold_and_shallow_limit_is_the_parabola():
    for S, D, EA, w in ((320.0, 9.0, 2.156e7, 9.8), (400.0, 40.0, 5e6, 15.0), (300.0, 75.0, 2e4, 9.8)):
        c = elastic_catenary(S, D, EA, w)
        H, L = c.H_N, c.unstretched_m
        assert H * L / EA + (2 * H / w) * math.asinh(w * L / (2 * H)) == pytest.approx(S, rel=1e-12)
        sag = w * L * L / (8 * EA) + (H / w) * (math.sqrt(1 + (w * L / (2 * H)) ** 2) - 1)
        assert sag == pytest.approx(D, rel=1e-10)
        assert c.support_tension_N == pytest.approx(math.hypot(H, w * L / 2), rel=1e-14)
    shallow = elastic_catenary(1000.0, 1.0, 1e15, 10.0)
    assert shallow.H_N == pytest.approx(10.0 * 1000.0**2 / 8.0, rel=1e-5)


@pytest.mark.parametrize(
    "change, expected",
    [({}, 0.003), ({"sag": 20.0}, 0.015), ({"sag": 40.0}, 0.060), ({"EA": 2.156e4}, -0.207)],
)
def test_reduced_statics_against_the_catenary(change, expected):
    """The issue's verifier's figures (thesis line and variants): +0.3 %, +1.5 %, +6.0 %, -20.7 %."""
    p = replace(LineParams(), **change)
    st = solve_statics(p)
    err = statics_error(st.static_tension_N, elastic_catenary(p.span, p.sag, p.EA, p.m * p.g))
    assert err == pytest.approx(expected, abs=0.0015)


def test_run_info_reports_the_statics_against_the_catenary():
    from solver import load_scenario, simulate

    info = simulate(load_scenario("thesis-8m")).info()
    cat = elastic_catenary(320.0, 9.0, 2.156e7, 9.8)
    assert info.catenary_tension_N == pytest.approx(cat.H_N, rel=1e-12)
    assert info.statics_error == pytest.approx(info.static_tension_N / cat.H_N - 1.0, rel=1e-12)
    assert info.catenary_strain == pytest.approx(cat.support_tension_N / 2.156e7, rel=1e-12)
    line = simulate(load_scenario("line-sections")).info()  # the section furthest from its catenary
    errors = [statics_error(sec.static_tension_N, elastic_catenary(p.span, p.sag, p.EA, p.m * p.g))
              for sec, p in zip(line.sections, load_scenario("line-sections").sections, strict=True)]  # fmt: skip
    assert line.statics_error == pytest.approx(max(errors, key=abs), rel=1e-9)
