"""The closed-form static state and the shedding account of a section with per-span masses
(`solver.model.shedding`, docs/ice_shedding.md sections 5 and 7), by hand."""

import numpy as np
import pytest

from solver.model.shedding import jump, row_rates, shed_static_state, static_loads, static_tension_star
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


def test_row_rates_are_the_static_accelerations_per_unit_mass():
    from types import SimpleNamespace

    mu, fz0, fy0 = 0.8, 0.4, -1.2
    f = SimpleNamespace(mu=mu, fz0=fz0, fy0=fy0, vb_rate=np.repeat([8.0 * mu - fz0, -fy0], 2))
    assert row_rates(f, np.ones(2)) is f.vb_rate
    b = row_rates(f, np.array([0.5, 2.0]))
    assert b == pytest.approx([8.0 * mu - 2.0 * fz0, 8.0 * mu - 0.5 * fz0, -2.0 * fy0, -0.5 * fy0], rel=1e-15)
    # the static state: rho T0 Y0'' = rho 8 mu - f_z0, i.e. Y0'' = b / T0 for the row
    qz, qy = static_loads(mu, np.array([0.5, 2.0]), fz0, fy0)
    assert 8.0 * qz / np.array([0.5, 2.0]) == pytest.approx(b[:2], rel=1e-15)
    assert 8.0 * qy / np.array([0.5, 2.0]) == pytest.approx(b[2:], rel=1e-15)


def test_energy_and_tension_bound_take_the_masses():
    from solver.model.cable import energy_star, tension_bound_star

    st = solve_statics(LineParams())
    s = np.linspace(0.0, 1.0, 41)
    Y = np.vstack([4.0 * s * (s - 1.0), 2.0 * s * (s - 1.0)])
    v = np.vstack([np.sin(np.pi * s), 0.5 * np.sin(2 * np.pi * s)])
    rho = np.array([0.5, 3.0])
    E1 = energy_star(v, Y, 0.9, st.mu, 0.0, 1.0 / 40)
    assert energy_star(v, Y, 0.9, st.mu, 0.0, 1.0 / 40, rho=np.ones(2)) == E1
    per_row = [energy_star(v[i : i + 1], Y[i : i + 1], 0.0, st.mu, 0.0, 1.0 / 40, Lambda=1.0) for i in range(2)]
    Er = energy_star(v, Y, 0.9, st.mu, 0.0, 1.0 / 40, rho=rho)
    assert Er == pytest.approx(rho @ per_row + 0.81, rel=1e-14)  # (Lambda / 2) T^2 = 0.81 has no rho
    E, T0 = -3.0, st.mu
    same = tension_bound_star(E, T0, 2, st.mu, st.S0, rho=np.ones(2))
    assert same == pytest.approx(tension_bound_star(E, T0, 2, st.mu, st.S0), rel=1e-13)
    # the bound's root: E / Lambda = T^2 / 2 - (8 mu / pi) sqrt(sum rho^2 / 2) sqrt(2 (T - S0))
    Tb = tension_bound_star(E, T0, 2, st.mu, st.S0, rho=rho)
    k = 8.0 * st.mu / np.pi * np.sqrt(np.sum(rho**2) / 2.0)
    assert 0.5 * Tb**2 - k * np.sqrt(2.0 * (Tb - st.S0)) == pytest.approx(E / 2.0, abs=1e-12)
