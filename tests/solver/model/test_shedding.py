"""The closed-form static state and the shedding account of a section with per-span masses
(`solver.model.shedding`, docs/ice_shedding.md sections 5 and 7), by hand."""

import numpy as np
import pytest

from solver.model.shedding import jump, shed_static_state, static_tension_star
from solver.model.statics import LineParams, solve_statics


@pytest.mark.parametrize("spans", [(), (320.0, 250.0, 400.0)])
def test_unshed_line_keeps_its_static_state(spans):
    st = solve_statics(LineParams(spans_m=spans) if spans else LineParams())
    s = shed_static_state(st, np.ones(st.params.n_spans), string_stiffness=True)
    assert s.T_uniform == pytest.approx(st.mu, rel=1e-14)
    assert s.T_star == pytest.approx(st.mu, rel=1e-12)
    assert np.max(np.abs(s.delta_m)) < 1e-12
    assert s.sag_m == pytest.approx(st.params.sag * st.lengths**2, rel=1e-12)  # D lambda^2


@pytest.mark.parametrize("S0, r", [(-1.8, 0.5), (0.3, 1e-4), (0.3, 2.0), (2.0, 1e-3), (0.0, 1.0)])
def test_cardano_root_is_the_one_above_max_0_S0_in_both_branches(S0, r):
    lam = np.array([1.0, 2.0])
    load2 = np.full(2, r * 3.0 / 8.0 * 3.0 / 9.0)  # (8/3) sum load2 lam^3 / Lambda = r
    T = static_tension_star(S0, load2, lam)
    assert T * T * (T - S0) == pytest.approx(r, rel=1e-13)
    assert T > max(S0, 0.0)
    assert T == pytest.approx(max(np.roots([1.0, -S0, 0.0, -r]).real), rel=1e-12)


def test_strings_and_sags_by_hand_and_the_far_end_stays_put():
    st = solve_statics(LineParams(n_spans=3))
    rho = np.array([0.5, 1.0, 2.0])
    s = shed_static_state(st, rho)
    T, mu = s.T_uniform, st.mu
    assert T * T * (T - st.S0) == pytest.approx(8.0 / 3.0 * mu**2 * np.sum(rho**2) / 3.0, rel=1e-13)
    step = (T - mu) - 8.0 / 3.0 * (mu**2 * rho**2 / T**2 - 1.0)
    assert s.X_star[1:3] == pytest.approx(np.cumsum(step)[:2], rel=1e-13)
    assert abs(s.X_star[3]) < 1e-13
    assert s.swing_deg[0] > 0.0 and s.swing_deg[1] > 0.0  # both towards the heavy span 3
    assert s.sag_m == pytest.approx(st.eps * st.L * mu * rho / T, rel=1e-13)


def test_jump_in_still_air_keeps_v_and_the_ice_takes_its_energy():
    st = solve_statics(LineParams())
    mu, N = st.mu, 2
    b = np.full(N, 8.0 * mu)
    # the static state before: int 8 mu Y0 = 8 mu (-(2/3) mu rho / T0) on unit spans, at rest
    rho0, rho1 = np.ones(N), np.array([0.5, 1.0])
    kp = 8.0 * mu * (-(2.0 / 3.0) * mu * rho0 / mu)
    j = jump(12.5, b, b, rho0, rho1, kp)
    assert np.all(j.dv == 0.0)
    assert j.energy_shed == pytest.approx(0.5 * 8.0 * mu * (-(2.0 / 3.0)), rel=1e-14)
    assert j.energy_shed < 0.0  # ice below the attachment level: E rises at the shedding
    # in wind the rows' load rate changes (b = 8 mu - f_z0 / rho) and v shifts by (b' - b) t_s
    fz0 = 0.3
    j = jump(12.5, 8.0 * mu - fz0 / rho0, 8.0 * mu - fz0 / rho1, rho0, rho1, kp)
    assert j.dv[:, 0] == pytest.approx([-fz0 * 12.5, 0.0], abs=1e-14)
