"""The independent full statics of a section after ice shedding (`solver.verification.shed_statics`) and the
reduced model's closed-form static state with unequal masses (`solver.model.shedding`, docs/ice_shedding.md)
against it."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from solver.model.shedding import shed_static_state
from solver.model.statics import LineParams, solve_statics
from solver.verification.shed_statics import section_after_shedding, shed_statics, span_shape, strung_lengths

EA, G, A = 2.156e7, 9.8, 3.0
#: 12.7 mm (half an inch) of radial ice at 917 kg/m^3 on the thesis conductor, its diameter taken as Hawk's.
ICE = 917.0 * math.pi * 0.0127 * (0.02179 + 0.0127)
ICED = 1.0 + ICE


def reference(m0, m1, spans=(320.0, 320.0), a=A):
    return section_after_shedding(list(spans), 9.0, a, EA, G, m0, np.asarray(m1, float))


def params(m, spans=(320.0, 320.0), a=A):
    if len(set(spans)) == 1:
        return LineParams(m=m, EA=EA, g=G, n_spans=len(spans), string_length=a)
    return LineParams(m=m, EA=EA, g=G, spans_m=tuple(spans), string_length=a)


@pytest.mark.parametrize("spans", [(320.0, 320.0), (320.0, 320.0, 320.0), (320.0, 250.0, 400.0)])
def test_equal_masses_give_the_lines_static_tension_and_plumb_strings(spans):
    ref = reference(1.0, [1.0] * len(spans), spans)
    st = solve_statics(params(1.0, spans))
    # the reduced model's tension is the catenary's to O(eps^2) (+0.3 % on the thesis line, catenary.py)
    assert ref.tension_N == pytest.approx(np.full(len(spans), st.static_tension_N), rel=5e-3)
    assert np.max(np.abs(ref.tension_N - ref.tension_N[0])) < 1e-8 * ref.tension_N[0]
    assert np.max(np.abs(ref.swing_deg)) < 1e-9
    if len(set(spans)) == 1:
        assert st.static_tension_N == pytest.approx(13978.0, rel=5e-5)
        assert ref.sag_m == pytest.approx(9.0, abs=1e-8)


def test_the_reference_solves_its_own_equations():
    """Every span ends where its neighbours' strings hold it, and every string's lower end is in equilibrium
    with the string's force along the string (recomputed here from the shapes' end slopes)."""
    spans, w = np.array([320.0, 250.0, 400.0]), np.array([9.8, 4.9, 12.0])
    L0 = strung_lengths(spans, EA, np.full(3, 9.8), 14000.0)
    ref = shed_statics(spans, A, EA, w, L0)
    x, z = ref.attach_x_m, ref.attach_z_m
    assert x[0] == z[0] == z[-1] == 0.0 and x[-1] == pytest.approx(970.0, abs=1e-12)
    # pivots at (kS, a): the lower ends on the circle of radius a
    assert np.hypot(x[1:3] - np.array([320.0, 570.0]), z[1:3] - A) == pytest.approx(A, rel=1e-12)
    forces = []
    for n in range(3):  # the vertical reaction at the left end: the one value with z(L0) = the ends' height step
        H = ref.tension_N[n]

        def rise(V, n=n, H=H):
            return span_shape(L0[n], H, V, w[n], EA)[1] - (z[n + 1] - z[n])

        V = brentq(rise, -w[n] * L0[n], 2 * w[n] * L0[n])
        xe, _ = span_shape(L0[n], H, V, w[n], EA)
        assert xe == pytest.approx(x[n + 1] - x[n], abs=1e-7)
        forces.append((H, V, w[n] * L0[n]))
    for k in range(2):  # cable forces on lower end k + 1, against the string's direction
        (H1, V1, W1), (H2, V2, _) = forces[k], forces[k + 1]
        fx, fz = H2 - H1, -(W1 - V1) - V2
        to_pivot = np.array([(320.0, 570.0)[k], A]) - np.array([x[k + 1], z[k + 1]])
        assert fx * to_pivot[1] - fz * to_pivot[0] == pytest.approx(0.0, abs=1e-6 * H1)  # parallel
        assert fz < 0.0  # the cable pulls it down: the string is in tension


@pytest.mark.parametrize("m", [1.0, ICED])
def test_shedding_half_the_ice_of_span_1_lifts_it_swings_the_string_and_drops_the_tension(m):
    m1 = [1.0 + 0.5 * (m - 1.0), m] if m > 1.0 else [0.5, 1.0]  # thesis line: half its mass
    before, after = reference(m, [m, m]), reference(m, m1)
    assert after.sag_m[0] < before.sag_m[0] - 1.0  # span 1 rises by metres
    assert after.sag_m[1] > before.sag_m[1]  # span 2 sags more: the string gave it length
    assert after.swing_deg[0] > 1.0  # towards span 2 (+x)
    assert np.all(after.tension_N < before.tension_N)
    assert after.tension_N[1] > after.tension_N[0]  # the swung string holds the difference


def ratios(m, m1, spans=(320.0, 320.0), a=A, string_stiffness=True):
    ref = reference(m, m1, spans, a)
    model = shed_static_state(solve_statics(params(m, spans, a)), np.asarray(m1) / m, string_stiffness)
    return model, ref


@pytest.mark.parametrize(
    "m, m1, spans",
    [
        (1.0, [0.5, 1.0], (320.0, 320.0)),  # the thesis line, half of span 1's mass shed
        (ICED, [1.0 + 0.5 * ICE, ICED], (320.0, 320.0)),  # iced, half of span 1's ice shed
        (ICED, [ICED, 1.0, ICED], (320.0, 320.0, 320.0)),  # all the ice of the middle span
        (1.0, [0.5, 1.0, 1.0], (320.0, 250.0, 400.0)),  # unequal spans
    ],
)
def test_closed_form_static_state_agrees_with_the_full_statics(m, m1, spans):
    model, ref = ratios(m, m1, spans)
    assert model.tension_N == pytest.approx(ref.tension_N, rel=1e-2)
    assert model.sag_m == pytest.approx(ref.sag_m, rel=1e-2)
    assert model.swing_deg == pytest.approx(ref.swing_deg, rel=3e-2)


def test_without_string_stiffness_the_uniform_tension_is_the_long_string_limit():
    """a = 1000 m: the strings swing as far but push back 300 x less, and the uniform tension of the running
    reduced model (docs/ice_shedding.md section 5) is the full statics' to its O(eps^2)."""
    model, ref = ratios(1.0, [0.5, 1.0], a=1000.0, string_stiffness=False)
    assert model.tension_N == pytest.approx(ref.tension_N, rel=5e-3)
    assert model.sag_m == pytest.approx(ref.sag_m, rel=5e-3)
    assert model.delta_m == pytest.approx(ref.attach_x_m[1:-1] - 320.0, rel=5e-2)
