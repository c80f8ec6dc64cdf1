"""The analytic checks of issue 6: Den Hartog's growth rate, the critical speed, the limit cycle.

sigma = -rho U d H / (4 m) - zeta omega, H = dC_L/dalpha + C_D at alpha0 (linear, quasi-steady), for
the two-loop mode sin(2 pi s) of one span, which does not change the tension to first order. With
C_L = a1 x + a3 x^3 and no drag the single-mode harmonic balance gives the antinode amplitude
A = (U / omega) sqrt(-16 a1 / (9 a3)). The expected numbers are these formulas, not earlier runs.
"""

import math

import numpy as np
import pytest

from solver import Simulation
from solver.model.aero import load_aero
from tests.wind_helpers import RHO, fit_growth, two_loop_history, two_loop_omega, wind_scenario

A1, CD0 = -3.0, 1.0  # H = A1 + CD0 = -2
D = 0.03


@pytest.mark.parametrize("U", [4.0, 8.0, 12.0])
def test_growth_rate_matches_den_hartog_at_three_wind_speeds(tmp_path, U):
    zeta, freq = 0.005, 0.369  # damping at about the two-loop frequency
    sim = Simulation(wind_scenario(tmp_path, [0.0, A1], [CD0], U, d=D, zeta=zeta, freq=freq))
    t, a = two_loop_history(sim)
    sigma, omega = fit_growth(t, a, two_loop_omega(sim))
    expected = -RHO * U * D * (A1 + CD0) / (4.0 * 1.0) - zeta * 2.0 * math.pi * freq
    assert sigma == pytest.approx(expected, rel=0.05)
    assert omega == pytest.approx(two_loop_omega(sim), rel=0.01)


def test_below_the_critical_speed_it_decays_above_it_grows(tmp_path):
    zeta, freq = 0.05, 0.369
    U_cr = 4.0 * 1.0 * zeta * 2.0 * math.pi * freq / (RHO * D * abs(A1 + CD0))
    rates = []
    for factor in (0.9, 1.1):
        sim = Simulation(wind_scenario(tmp_path, [0.0, A1], [CD0], factor * U_cr, d=D, zeta=zeta, freq=freq))
        t, a = two_loop_history(sim)
        rates.append(fit_growth(t, a, two_loop_omega(sim))[0])
        expected = -RHO * factor * U_cr * D * (A1 + CD0) / 4.0 - zeta * 2.0 * math.pi * freq
        assert rates[-1] == pytest.approx(expected, rel=0.1)  # +-1.2e-2 1/s: a tenth is 1e-3 1/s
    assert rates[0] < 0.0 < rates[1]


@pytest.mark.parametrize("start", [0.6, 1.4])
def test_cubic_lift_settles_at_the_harmonic_balance_amplitude(tmp_path, start):
    aero = load_aero("den-hartog-cubic")  # the shipped set: C_L = -x + 300 x^3, no drag
    a1, a3 = aero.cl[1], aero.cl[3]
    U, d = 10.0, 0.05
    probe = Simulation(wind_scenario(tmp_path, aero.cl, aero.cd, U, d=d, t_end=0.1))
    A = U / two_loop_omega(probe) * math.sqrt(-16.0 * a1 / (9.0 * a3))
    sim = Simulation(wind_scenario(tmp_path, aero.cl, aero.cd, U, d=d, amp=start * A, t_end=25.0))
    t, a = two_loop_history(sim)
    last_two_periods = t > t[-1] - 2 * (2.0 * math.pi / two_loop_omega(sim))
    assert np.max(np.abs(a[last_two_periods])) == pytest.approx(A, rel=0.05)
