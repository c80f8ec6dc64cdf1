"""Quasi-steady aerodynamic forces and the coefficient sets (solver/aero.py)."""

import math

import numpy as np
import pytest

from solver.errors import InputError
from solver.model.aero import AeroSet, forces, load_aero, parse_aero, shipped_aero_names


def test_shipped_sets_load_and_label_illustrative_numbers():
    names = shipped_aero_names()
    assert {"iced-crescent-illustrative", "den-hartog-cubic", "bare-circular"} <= set(names)
    for name in names:
        aero = load_aero(name)
        cl, cd = aero.coefficients(np.radians([0.0, 20.0, 45.0]))
        assert np.all(np.isfinite(cl)) and np.all(cd >= 0.0)
    assert "ILLUSTRATIVE" in load_aero("iced-crescent-illustrative").description


def test_iced_set_gallops_only_where_the_lift_falls():
    aero = load_aero("iced-crescent-illustrative")
    assert aero.den_hartog_H(math.radians(40.0)) < 0.0
    assert aero.den_hartog_H(math.radians(0.0)) > 0.0
    # H is the slope of the table's spline plus C_D: compare with a centred difference
    a, h = math.radians(45.0), 1e-6
    cl = aero.coefficients(np.array([a - h, a + h]))[0]
    assert aero.den_hartog_H(a) == pytest.approx((cl[1] - cl[0]) / (2 * h) + aero.coefficients(np.array(a))[1])


def test_forces_of_a_section_at_rest_are_drag_downwind_and_lift_up():
    aero = AeroSet("t", "", "polynomial", cl=(0.3,), cd=(1.2,))
    Fy, Fz = forces(aero, 10.0, 1.2, 0.03, 0.0, np.zeros(1), np.zeros(1))
    q = 0.5 * 1.2 * 100.0 * 0.03
    assert Fy[0] == pytest.approx(q * 1.2) and Fz[0] == pytest.approx(q * 0.3)


def test_forces_follow_the_relative_wind_of_a_moving_section():
    # a section moving down at zdot sees the wind from below: V_r = (U, -zdot) turned up by atan(zdot/U)
    aero = AeroSet("t", "", "polynomial", cl=(0.0, -2.0), cd=(1.0,))
    U, zdot = 8.0, -2.0
    Fy, Fz = forces(aero, U, 1.0, 0.1, 0.0, np.zeros(1), np.array([zdot]))
    vr = np.array([U, -zdot])
    alpha = math.atan2(vr[1], vr[0])
    eD = vr / np.linalg.norm(vr)
    eL = np.array([-eD[1], eD[0]])
    F = 0.5 * 1.0 * vr @ vr * 0.1 * (1.0 * eD + (-2.0 * alpha) * eL)
    assert (Fy[0], Fz[0]) == pytest.approx(tuple(F), rel=1e-12)


def test_linearised_vertical_force_is_den_hartog():
    aero = AeroSet("t", "", "polynomial", cl=(0.0, -3.0), cd=(1.0,))
    U, rho, d, zdot = 10.0, 1.225, 0.04, 1e-4
    _, Fz = forces(aero, U, rho, d, 0.0, np.zeros(1), np.array([zdot]))
    assert Fz[0] / zdot == pytest.approx(-0.5 * rho * U * d * (-3.0 + 1.0), rel=1e-6)


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"kind": "spline", "cl": [0.0], "cd": [1.0]}, "kind must be"),
        ({"kind": "polynomial", "cd": [1.0]}, "needs cl"),
        ({"kind": "polynomial", "cl": [], "cd": [1.0]}, "non-empty list"),
        ({"kind": "polynomial", "cl": ["a"], "cd": [1.0]}, "list of numbers"),
        ({"kind": "table", "alpha_deg": [0, 1, 2, 3], "cl": [0, 0, 0], "cd": [1, 1, 1, 1]}, "one value per"),
        ({"kind": "table", "alpha_deg": [0, 2, 1, 3], "cl": [0] * 4, "cd": [1] * 4}, "increase strictly"),
        ({"kind": "polynomial", "cl": [0.0], "cd": [1.0], "cx": [1]}, "unknown key 'cx'"),
    ],
)
def test_bad_aero_sets_give_one_line_errors(doc, message):
    with pytest.raises(InputError, match=message) as exc:
        parse_aero(doc, "bad", "bad.toml")
    assert "\n" not in str(exc.value)


def test_unknown_set_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown aero set 'nope'"):
        load_aero("nope")
    with pytest.raises(InputError, match="does not exist"):
        load_aero(str(tmp_path / "missing.toml"))
