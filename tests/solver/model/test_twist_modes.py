"""The twist's modal pieces (docs/torsion.md sections 1.2, 3, 4, 5, 7 items 3, 5, 6, 9): the exact step of one
mode against the matrix exponential, the ice's inertia, the bundle's equivalent section, the pendulums' modes.
Expected numbers are closed forms or the docs' hand calculations, not earlier runs."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from solver.model.torsion import ice_inertia
from solver.model.twist_modes import Pendulum, SpanModes, pendulum_frequency_exact, step_exact


def van_loan(eta, eta_t, w2, gamma, g0, g1, h):
    """Independent reference: exp(h [[A, e2, 0], [0, 0, 1], [0, 0, 0]]) (docs/torsion.md section 3)."""
    A = np.array([[0.0, 1.0], [-w2, -gamma]])
    big = np.zeros((4, 4))
    big[:2, :2] = A
    big[1, 2] = 1.0
    big[2, 3] = 1.0
    E = expm(h * big)
    x = E[:2, :2] @ np.array([eta, eta_t]) + E[:2, 2] * g0 + E[:2, 3] * g1
    return x


@pytest.mark.parametrize("zeta", [0.01, 0.5, 1.0, 1.5])
@pytest.mark.parametrize("g1", [0.0, 0.7])
def test_one_mode_step_is_the_matrix_exponential(zeta, g1):
    w = 3.0
    gamma = 2.0 * zeta * w
    for h in (0.01, 0.3, 2.0):
        eta, eta_t, w2 = (np.array([x]) for x in (0.4, -1.1, w * w))
        got = step_exact(eta, eta_t, w2, gamma, np.array([0.25]), np.array([g1]), h)
        ref = van_loan(0.4, -1.1, w * w, gamma, 0.25, g1, h)
        np.testing.assert_allclose([got[0][0], got[1][0]], ref, rtol=1e-11, atol=1e-12)


def test_free_undamped_mode_keeps_its_energy_over_1e5_steps_at_omega_h_20():
    w, h = 5.0, 4.0  # omega h = 20: far beyond any explicit scheme's stability
    eta, eta_t = np.array([1.0]), np.array([0.3])
    E0 = 0.5 * (eta_t**2 + w * w * eta**2)
    zero = np.zeros(1)
    for _ in range(100_000):
        eta, eta_t = step_exact(eta, eta_t, np.array([w * w]), 0.0, zero, zero, h)
    assert 0.5 * (eta_t**2 + w * w * eta**2) == pytest.approx(E0, rel=1e-10)


def test_ice_inertia_of_drake_under_12_7_mm():
    # docs/torsion.md section 1.2: m_i = 1.4665 kg/m, I_ice = 6.706e-4 kg m concentric, 6.972e-4 at e = 5 mm
    m_i, I0 = ice_inertia(0.02814, 0.0127, 900.0, 0.0)
    assert m_i == pytest.approx(900.0 * math.pi * 0.0127 * (0.02814 + 0.0127), rel=1e-12)
    assert m_i == pytest.approx(1.4665, abs=1e-4)
    assert I0 == pytest.approx(6.706e-4, rel=2e-4)
    assert ice_inertia(0.02814, 0.0127, 900.0, 0.005)[1] == pytest.approx(6.972e-4, rel=2e-4)


def test_span_frequencies_are_the_string_of_the_twist():
    GJ, I, L = 159.0, 2e-4, 320.253
    f = SpanModes(L, 10, I).frequencies_hz(GJ, 0.0)
    k = np.arange(1, 11)
    np.testing.assert_allclose(f, k / (2.0 * L) * math.sqrt(GJ / I), rtol=1e-12)
    kg = 0.03  # a gravity stiffness per length adds omega^2 = k_g / I to every mode
    f2 = SpanModes(L, 10, I).frequencies_hz(GJ, kg)
    np.testing.assert_allclose((2 * math.pi * f2) ** 2, (2 * math.pi * f) ** 2 + kg / I, rtol=1e-12)


# Drake 4-bundle at 0.45 m on the thesis span (docs/torsion.md section 4): GJ_b 9,852.3 N m^2, I_b 0.6601 kg m
GJ_B, I_B, L_T = 9852.3, 0.6601, 320.466


# docs/torsion.md section 5's table: the exact root, and the modal values at K = 5, 20, 50, 200 (converging from
# above like 1/K: a point load)
TABLE = [(10.0, 0.3, 0.20669, (0.20692, 0.20676, 0.20672, 0.20670)),
         (20.0, 0.5, 0.23352, (0.23514, 0.23399, 0.23370, 0.23356))]  # fmt: skip


@pytest.mark.parametrize(("mass", "arm", "exact_hz", "modal_hz"), TABLE)
def test_pendulum_at_mid_span_shifts_the_first_torsional_mode(mass, arm, exact_hz, modal_hz):
    J, k = mass * arm * arm, mass * 9.81 * arm
    bare = SpanModes(L_T, 5, I_B).frequencies_hz(GJ_B, 0.0)[0]
    assert bare == pytest.approx(0.19061, abs=1e-5)
    exact = pendulum_frequency_exact(GJ_B, I_B, L_T, 0.5 * L_T, J, k, bare)
    assert exact == pytest.approx(exact_hz, abs=1e-5)
    prev = None
    for K, table_hz in zip((5, 20, 50, 200), modal_hz, strict=True):
        fK = SpanModes(L_T, K, I_B, (Pendulum(0.5 * L_T, J, k),)).frequencies_hz(GJ_B, 0.0)[0]
        assert fK == pytest.approx(table_hz, abs=1e-5)
        assert fK >= exact - 1e-12  # a Galerkin truncation bounds the root from above
        assert prev is None or fK <= prev + 1e-12  # and converges to it as modes are added
        prev = fK
    assert prev - exact < 0.3 * (modal_hz[0] - exact)  # within the truncation error, shrinking like 1/K
    # Rayleigh's quotient with the bare first mode is the one-mode Galerkin value (docs section 5)
    rayleigh = math.sqrt((GJ_B * (math.pi / L_T) ** 2 * L_T / 2 + k) / (I_B * L_T / 2 + J)) / (2 * math.pi)
    f1 = SpanModes(L_T, 1, I_B, (Pendulum(0.5 * L_T, J, k),)).frequencies_hz(GJ_B, 0.0)[0]
    assert f1 == pytest.approx(rayleigh, rel=1e-12)


def test_pendulum_modes_are_the_dense_generalised_eigenproblem():
    K, a = 12, 0.3 * L_T
    J, k = 10.0 * 0.09, 10.0 * 9.81 * 0.3
    sm = SpanModes(L_T, K, I_B, (Pendulum(a, J, k),))
    # independent assembly: phi_j(a) phi_k(a) rank-one terms on the sine basis' diagonal matrices
    phi = np.sin(np.arange(1, K + 1) * math.pi * a / L_T)
    M = I_B * L_T / 2 * np.eye(K) + J * np.outer(phi, phi)
    Kst = np.diag(GJ_B * (np.arange(1, K + 1) * math.pi / L_T) ** 2 * L_T / 2) + k * np.outer(phi, phi)
    ref = np.sort(np.linalg.eigvals(np.linalg.solve(M, Kst)).real)
    w2, V = sm.modes(GJ_B, 0.0)
    np.testing.assert_allclose(w2, ref, rtol=1e-10)
    np.testing.assert_allclose(V.T @ M @ V, np.eye(K), atol=1e-10)
