"""Linear stability (issue 21, item 5; docs/torsion.md section 6). Every expectation is a closed form or a number of
docs/torsion.md (computed there from the formulas by hand), or an independent linearisation (the modal cable of
`solver.model.modes`), never a number the stability code produced."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import brentq

from solver.model import stability as S
from solver.model.aero import AeroSet
from solver.model.forcing import Forcing
from solver.model.modes import ModalCable
from solver.model.statics import solve_statics
from solver.model.torsion import TorsionSection
from solver.scenario import parse_scenario
from tests.wind_helpers import two_loop_omega, wind_scenario

RHO = 1.225


def section(I=0.01, m=1.0, d=0.05, R_t=0.0, S_z=0.0, S_y=0.0, offsets=((0.0, 0.0),)) -> TorsionSection:
    return TorsionSection(GJ_own=1.0, r2=0.0, I=I, m=m, S_y=S_y, S_z=S_z, k_g=0.0, ice_moment=0.0, R_t=R_t, d=d,
                          offsets=offsets, zeta=0.005)  # fmt: skip


def closed_matrices(cl, cd, cm, cl1, cd1, cm1, U, d, R_t):
    """docs/torsion.md section 6: C_a, K_a per length with F = F0 - C_a q_t - K_a q."""
    Q, b = 0.5 * RHO * U * U * d, 0.5 * RHO * U * d
    C = b * np.array([[2 * cd, cd1 - cl, (cd1 - cl) * R_t], [2 * cl, cl1 + cd, (cl1 + cd) * R_t],
                      [2 * d * cm, d * cm1, d * cm1 * R_t]])  # fmt: skip
    K = -Q * np.array([[0, 0, cd1], [0, 0, cl1], [0, 0, d * cm1]])
    return C, K


def test_finite_differences_of_the_force_law_are_the_closed_matrices():
    """A general point: lift, drag slope, moment and R_t all non-zero, alpha0 off the expansion point."""
    a0 = 0.1
    aero = AeroSet("t", "", "polynomial", cl=(0.3, 0.5, -2.0), cd=(1.0, 0.2, 0.7), cm=(0.02, -0.05, 0.4))
    cl, cd, cm = 0.3 + 0.5 * a0 - 2.0 * a0**2, 1.0 + 0.2 * a0 + 0.7 * a0**2, 0.02 - 0.05 * a0 + 0.4 * a0**2
    cl1, cd1, cm1 = 0.5 - 4.0 * a0, 0.2 + 1.4 * a0, -0.05 + 0.8 * a0
    C, K = S.aero_matrices(section(R_t=0.02), aero, 12.0, RHO, a0)
    Ce, Ke = closed_matrices(cl, cd, cm, cl1, cd1, cm1, 12.0, 0.05, 0.02)
    np.testing.assert_allclose(C, Ce, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(K, Ke, rtol=1e-7, atol=1e-10)
    C2, K2 = S.aero_matrices(None, aero, 12.0, RHO, a0, d=0.05)  # no twist: the y, z block of aero.forces
    np.testing.assert_allclose(C2, Ce[:2, :2], rtol=1e-7, atol=1e-10)
    assert not K2.any()


def test_bundle_lever_arm_damping():
    """docs/torsion.md section 4: a symmetric 4-bundle (R_t = 0) has c_th,a = b d (sum r^2 / 2)(3 C_D + C_L') for
    any C_L, C_D', no force from the twist rate, and n times one subconductor's translational damping."""
    r = 0.45 / (2.0 * math.sin(math.pi / 4))
    offs = tuple((r * math.cos(a), r * math.sin(a)) for a in (math.pi / 4 + k * math.pi / 2 for k in range(4)))
    aero = AeroSet("t", "", "polynomial", cl=(0.2, 0.5), cd=(1.0, 0.3), cm=())
    d, U = 0.02814, 10.0
    b = 0.5 * RHO * U * d
    C, K = S.aero_matrices(section(d=d, offsets=offs, I=0.66), aero, U, RHO, 0.0)
    assert C[2, 2] == pytest.approx(b * d * 0 + b * (4 * r * r / 2) * (3 * 1.0 + 0.5), rel=1e-7)
    assert abs(C[0, 2]) < 1e-9 and abs(C[1, 2]) < 1e-9
    assert C[1, 1] == pytest.approx(4 * b * (0.5 + 1.0), rel=1e-7)
    assert C[0, 0] == pytest.approx(4 * b * 2 * 1.0, rel=1e-7)
    # Drake 4-bundle at 10 m/s, C_D = 1, C_L' = 0: 0.1047 N m s (docs section 4)
    C0, _ = S.aero_matrices(section(d=d, offsets=offs), AeroSet("t", "", "polynomial", cl=(0.0,), cd=(1.0,)), U, RHO, 0)
    assert C0[2, 2] == pytest.approx(0.1047, abs=1e-4)


# -- the worked example of docs/torsion.md section 6 --------------------------------------------------------------

WZ, WTH = 2 * math.pi * 0.30, 2 * math.pi * 0.25


def worked(cm1=-0.05, R_t=0.0, S_z=0.0, U=10.0, f_th=0.25):
    aero = AeroSet("we", "", "polynomial", cl=(0.0, 0.5), cd=(1.0,), cm=(0.0, cm1))
    ts = section(R_t=R_t, S_z=S_z)
    C, K = S.aero_matrices(ts, aero, U, RHO, 0.0)
    wth = 2 * math.pi * f_th
    lam = S.single_mode(1.0, 0.01, 0.0, S_z, WZ, wth, 2 * 0.005 * WZ, 2 * 0.005 * 0.01 * wth, 0.0, C, K)
    return sorted(lam, key=lambda x: -x.real)


def test_worked_example_quartic_roots():
    lam = worked()
    assert lam[0].real == pytest.approx(0.019179, abs=1e-5) and lam[0].imag == pytest.approx(1.749118, abs=1e-5)
    vert = min(lam, key=lambda x: abs(x.imag - 1.919218))
    assert vert.real == pytest.approx(-0.266145, abs=1e-5) and vert.imag == pytest.approx(1.919218, abs=1e-5)
    y = min(lam, key=lambda x: abs(x.real + 0.31567))
    assert y.imag == pytest.approx(1.85833, abs=1e-5)
    # the docs' quartic itself, divided by m I
    roots = np.roots([1.0, 0.493933, 6.793596, 1.484687, 11.487128])
    assert max(roots.real) == pytest.approx(lam[0].real, abs=2e-6)


@pytest.mark.parametrize(
    "kw, sigma, f_hz",
    [
        ({"cm1": 0.0}, -0.00785, 0.25000),
        ({"R_t": 0.025}, 0.01946, 0.27834),
        ({"S_z": 0.006}, -0.06616, 0.22705),
        ({"f_th": 0.27}, 0.00204, 0.29377),
        ({"f_th": 0.28}, -0.01273, 0.30209),
    ],
)
def test_worked_example_variants(kw, sigma, f_hz):
    """docs/torsion.md section 6's variants table: the growing or least-damped twist-like eigenvalue."""
    lam = [x for x in worked(**kw) if abs(x.real + 0.31567) > 1e-4]  # the y mode decouples
    near = min(lam, key=lambda x: abs(x.imag / (2 * math.pi) - f_hz))
    assert near.real == pytest.approx(sigma, abs=1e-5)
    assert near.imag / (2 * math.pi) == pytest.approx(f_hz, abs=1e-5)


def test_worked_example_without_wind():
    lam = worked(U=0.0)
    got = sorted(round(x.real, 5) for x in lam)
    assert got == pytest.approx([-0.00942, -0.00942, -0.00785], abs=1e-5)
    assert sorted(x.imag / (2 * math.pi) for x in lam) == pytest.approx([0.25, 0.30, 0.30], abs=1e-4)


# -- scenarios ----------------------------------------------------------------------------------------------------


def aero_file(tmp_path, cl, cd, cm=()):
    p = tmp_path / "aero.toml"
    p.write_text(f'kind = "polynomial"\ncl = {list(cl)}\ncd = {list(cd)}\n' + (f"cm = {list(cm)}\n" if cm else ""))
    return str(p)


def one_span(tmp_path, cl, cd, cm=(), U=10.0, torsion=None, damping=None, n_spans=1, d=0.05):
    doc = {"line": {"n_spans": n_spans, "diameter_m": d}, "run": {"t_end_s": 1.0}}
    if U is not None:
        doc["wind"] = {"speed_m_s": U, "aero": aero_file(tmp_path, cl, cd, cm)}
    if torsion:
        doc["torsion"] = torsion
    if damping:
        doc["damping"] = damping
    return parse_scenario(doc, "t")


def scales(sc):
    st = solve_statics(sc.line)
    H = Forcing.build(sc, st).equilibrium_tension() * st.T_ref
    return st, H, st.L


def mode_of(res, k, dof, span=1):
    return next(m for m in res.modes if m.k == k and m.dominant == dof and m.span == span)


@pytest.mark.parametrize("U", [4.0, 8.0, 12.0])
def test_den_hartog_two_loop_mode_of_the_wind_test(tmp_path, U):
    """tests/solver/model/test_wind_den_hartog.py's scenario: sigma = -rho U d H / (4 m) - zeta omega exactly (C_L = 0,
    C_D' = 0: y and z decouple) at the two-loop frequency; the vertical row alone grows: Den Hartog."""
    zeta, freq, A1, CD0, D = 0.005, 0.369, -3.0, 1.0, 0.03
    sc = wind_scenario(tmp_path, [0.0, A1], [CD0], U, d=D, zeta=zeta, freq=freq)
    res = S.line_stability(sc)
    m = mode_of(res, 2, "z")
    assert m.growth_rate == pytest.approx(-RHO * U * D * (A1 + CD0) / 4.0 - zeta * 2 * math.pi * freq, rel=1e-7)
    from solver import Simulation

    assert abs(m.eigenvalue) == pytest.approx(two_loop_omega(Simulation(sc)), rel=1e-7)  # undamped omega = |lambda|
    assert m.mechanism.startswith("Den Hartog")
    assert res.unstable and res.max_growth_rate >= m.growth_rate


def test_nigol_one_dof_limit(tmp_path):
    """No force coefficients, C_M' < 0, R_t = d/2: the twist row is alone (the moment from vertical velocity does
    not feed back): sigma = -zeta omega_th1 - rho U d^2 R_t C_M' / (4 I) for every twist mode (c_th is
    mass-proportional); the mechanism is torsional."""
    I, d, zeta, cm1, U = 2e-3, 0.05, 0.002, -0.4, 10.0
    sc = one_span(tmp_path, [0.0], [0.0], [0.0, cm1], U=U, d=d,
                  torsion={"GJ_N_m2": 400.0, "inertia_kg_m": I, "damping_ratio": zeta})  # fmt: skip
    st, H, L = scales(sc)
    w1 = math.pi / (L * 1.0) * math.sqrt(400.0 / I)
    expected = -zeta * w1 - RHO * U * d * d * (d / 2) * cm1 / (4 * I)
    res = S.line_stability(sc, 6)
    for k in (1, 2, 5):
        m = mode_of(res, k, "theta")
        assert m.growth_rate == pytest.approx(expected, rel=1e-7)
        wk2 = 400.0 * (k * math.pi / L) ** 2 / I - 0.5 * RHO * U * U * d * d * cm1 / I  # wind-on stiffness
        assert abs(m.eigenvalue) == pytest.approx(math.sqrt(wk2), rel=1e-7)
    assert "torsional (Nigol" in res.least_stable.mechanism


def test_den_hartog_one_dof_limit_formula(tmp_path):
    """sigma = -zeta omega - rho U d (C_L' + C_D) / (4 m), c = 2 zeta m omega from [damping] at omega."""
    sc = one_span(tmp_path, [0.0, -2.5], [1.0], U=7.0, damping={"ratio": 0.004, "frequency_hz": 0.4})
    res = S.line_stability(sc)
    m = mode_of(res, 4, "z")
    assert m.growth_rate == pytest.approx(-0.004 * 2 * math.pi * 0.4 - RHO * 7.0 * 0.05 * (-1.5) / 4.0, rel=1e-7)


def test_worked_example_as_a_line(tmp_path):
    """The worked example's aerodynamics on a span's two-loop mode (no tension change): the eigenvalues are the roots
    of docs section 6's quartic with the span's own omega_z = 2 pi c / L and omega_th = 2 pi sqrt(GJ / I) / L, c_th =
    2 zeta I omega_th1 (the first mode's: half omega_th)."""
    I, zeta = 0.01, 0.005
    base = one_span(tmp_path, [0.0, 0.5], [1.0], [0.0, -0.05], U=10.0)
    st, H, L = scales(base)
    c = math.sqrt(H / 1.0)
    wz = 2 * math.pi * c / L
    GJ = I * (0.25 * L) ** 2  # omega_th of k = 2: 2 pi 0.25 rad/s
    cz = 4 * math.pi * 1.0 * 0.005 * 0.30
    sc = one_span(tmp_path, [0.0, 0.5], [1.0], [0.0, -0.05], U=10.0,
                  torsion={"GJ_N_m2": GJ, "inertia_kg_m": I, "damping_ratio": zeta, "characteristic_radius_m": 0.0},
                  damping={"ratio": 0.005, "frequency_hz": 0.30})  # fmt: skip
    wth = 2 * math.pi * 0.25
    Q, b, d = 0.5 * RHO * 100 * 0.05, 0.5 * RHO * 10 * 0.05, 0.05
    p1 = np.array([1.0, cz + 1.5 * b, wz * wz])
    p2 = np.array([I, 2 * zeta * I * wth / 2, I * wth * wth - Q * d * (-0.05)])
    quartic = np.polymul(p1, p2)
    quartic[3] += Q * 0.5 * b * d * (-0.05)
    roots = np.roots(quartic)
    res = S.line_stability(sc)
    got = [m.eigenvalue for m in res.modes if m.k == 2 and m.shares[0] < 0.5]
    assert len(got) == 2
    for r in roots[roots.imag > 0]:
        assert min(abs(g - r) for g in got) < 1e-8 * abs(r)
    top = max(got, key=lambda x: x.real)
    assert top.real > 0
    mode = next(m for m in res.modes if m.eigenvalue == top)
    assert mode.mechanism == "aerodynamic z-theta coupling"


# -- the tension coupling of the odd modes ------------------------------------------------------------------------


def modal_cable_frequencies(n_spans, mu, K, omega_ref):
    """Eigenfrequencies [rad/s] of the modal cable (`solver.model.modes`) linearised about z = 0 by finite
    differences: the project's own in-plane Galerkin system (scaled) with the tension law."""
    mc = ModalCable(n_spans, mu, K)
    n = n_spans * K

    def acc(x):
        z = x.reshape(n_spans, K)
        return mc.acceleration(z, mc.tension(z)).ravel()

    J = np.zeros((n, n))
    h = 1e-6
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        J[:, i] = (acc(e) - acc(-e)) / (2 * h)
    w2 = np.sort(np.linalg.eigvals(-J).real)
    return np.sqrt(w2) * omega_ref


@pytest.mark.parametrize("n_spans", [1, 2, 3])
def test_in_plane_frequencies_match_the_modal_cable(tmp_path, n_spans):
    sc = one_span(tmp_path, [0.0], [0.0], U=None, n_spans=n_spans)
    st = solve_statics(sc.line)
    K = 8
    res = S.line_stability(sc, K)
    z = np.sort([2 * math.pi * m.frequency_hz for m in res.modes if m.dominant == "z"])
    np.testing.assert_allclose(z, modal_cable_frequencies(n_spans, st.mu, K, st.omega_ref), rtol=1e-7)
    y = np.sort([2 * math.pi * m.frequency_hz for m in res.modes if m.dominant == "y"])  # no wind: taut string
    c = math.sqrt(st.static_tension_N / sc.line.m)
    taut = np.sort(np.repeat(np.arange(1, K + 1) * math.pi * c / st.L, n_spans))
    np.testing.assert_allclose(y, taut, rtol=1e-9)
    assert all(m.growth_rate < 1e-9 for m in res.modes)  # without wind and damping: nothing grows


def test_lowest_symmetric_mode_of_the_thesis_span(tmp_path):
    """One thesis span: the symmetric in-plane mode of the continuous reduced model solves
    tan x = x - (mu / 16) x^3, omega = 2 x sqrt(mu) omega_ref (Irvine's lambda^2 = 64 / mu); K = 8 sines within 1e-3,
    K = 64 within 2e-5."""
    sc = one_span(tmp_path, [0.0], [0.0], U=None)
    st = solve_statics(sc.line)
    x = brentq(lambda x: math.tan(x) - x + st.mu / 16 * x**3, math.pi / 2 + 1e-9, 3 * math.pi / 2 - 1e-9)
    exact = 2 * x * math.sqrt(st.mu) * st.omega_ref
    for K, tol in ((8, 1e-3), (64, 2e-5)):
        res = S.line_stability(sc, K)
        w = min(2 * math.pi * m.frequency_hz for m in res.modes if m.dominant == "z" and m.k == 1)
        assert w == pytest.approx(exact, rel=tol)
        assert w > 2 * math.pi * math.sqrt(st.static_tension_N) / (2 * st.L)  # lifted above the taut string


def test_antiphase_odd_modes_keep_the_taut_string_frequency(tmp_path):
    """Two spans in antiphase do not change the tension: the odd modes' second family stays at k pi c / L, also
    under wind (the static load plane swung)."""
    sc = one_span(tmp_path, [0.0], [1.0], U=15.0, n_spans=2)
    st, H, L = scales(sc)
    res = S.line_stability(sc, 4)
    c = math.sqrt(H / sc.line.m)
    f1 = [m.eigenvalue for m in res.modes if m.k == 1]
    assert min(abs(abs(x) - math.pi * c / L) for x in f1) < 1e-9 * math.pi * c / L


# -- pendulums (docs section 5) -----------------------------------------------------------------------------------


def bundle_doc(pendulums):
    return {"line": {"conductor": "drake", "span_m": 320.0, "sag_m": 9.0, "n_spans": 1,
                     "bundle": {"subconductors": 4, "spacing_m": 0.45}},
            "torsion": {"GJ_N_m2": 159.0, "inertia_kg_m": 2e-4}, "run": {"t_end_s": 1.0},
            "pendulum": pendulums}  # fmt: skip


def exact_pendulum_hz(GJ, I, L, J, k):
    def f(freq):
        w = 2 * math.pi * freq
        kap = w * math.sqrt(I / GJ)
        return 2 * GJ * kap / math.tan(kap * L / 2) + k - w * w * J

    return brentq(f, 0.01, 0.999 * math.pi / (L / 2 * math.sqrt(I / GJ)) / (2 * math.pi), xtol=1e-14)


@pytest.mark.parametrize(
    "mass, arm, exact_doc, modal_doc",
    [(10.0, 0.3, 0.20669, {5: 0.20692, 20: 0.20676}), (20.0, 0.5, 0.23352, {5: 0.23514, 20: 0.23399})],
)
def test_pendulum_frequencies(mass, arm, exact_doc, modal_doc):
    """Drake 4-bundle, one pendulum at mid-span: the K-mode eigenvalue equals the hand-built K v = omega^2 M v
    (docs section 5) to 1e-10, lies above the exact root within the truncation, and both agree with docs section 5's
    table to the table's statics (its L = 320.466 m against the model's unstretched 320.45 m: 2e-4)."""
    sc = parse_scenario(bundle_doc([{"span": 1, "position_m": 160.0, "mass_kg": mass, "arm_m": arm}]), "p")
    st = solve_statics(sc.line)
    H, L = st.static_tension_N, st.L
    r = 0.45 / (2 * math.sin(math.pi / 4))
    n, m_s = 4, sc.line.m / 4
    GJ = n * 159.0 + H * r * r  # GJ_b = sum GJ_i + (H / n) sum r_i^2
    I = n * (2e-4 + m_s * r * r)
    J, kp = mass * arm * arm, mass * sc.line.g * arm
    exact = exact_pendulum_hz(GJ, I, L, J, kp)
    assert exact == pytest.approx(exact_doc, rel=2e-4)
    for K in (5, 20):
        kk = np.arange(1, K + 1)
        phi = np.sin(kk * math.pi * 160.0 / 320.0)  # the pendulum at 160 m of the 320 m span (mid-span)
        Mm = I * L / 2 * np.eye(K) + J * np.outer(phi, phi)
        Km = np.diag(GJ * (kk * math.pi / L) ** 2 * L / 2) + kp * np.outer(phi, phi)
        f_hand = math.sqrt(eigh(Km, Mm, eigvals_only=True)[0]) / (2 * math.pi)
        res = S.line_stability(sc, K)
        f = min(m.frequency_hz for m in res.modes if m.dominant == "theta")
        assert f == pytest.approx(f_hand, rel=1e-10)
        assert 0.0 < f - exact < 1.2 * (modal_doc[K] - exact_doc)
        assert f == pytest.approx(modal_doc[K], rel=2e-4)


def test_pendulum_shifts_the_bundle_twist_off_the_vertical():
    """Without a pendulum the bundle's first twist frequency is f_z1 sqrt((1 + a)/(1 + b)) (docs section 4: 0.19061 Hz
    for the Drake 4-bundle), the pendulum lifts it (detuning)."""
    bare = parse_scenario({k: v for k, v in bundle_doc([]).items() if k != "pendulum"}, "b")
    f0 = min(m.frequency_hz for m in S.line_stability(bare, 4).modes if m.dominant == "theta")
    assert f0 == pytest.approx(0.19061, rel=1e-4)
    hung = parse_scenario(bundle_doc([{"span": 1, "position_m": 160.0, "mass_kg": 10.0, "arm_m": 0.3}]), "p")
    assert min(m.frequency_hz for m in S.line_stability(hung, 4).modes if m.dominant == "theta") > f0 * 1.08


# -- mechanisms and the whole line --------------------------------------------------------------------------------


def test_inertial_coupling_is_named(tmp_path):
    """Classical flutter: ice on the leeward side (S_z < 0) and lift from twist (C_L' = 3, C_D = 0.1: Den Hartog
    stable, no moment), twist tuned to the vertical (GJ / I = H / m). Neither row alone grows; switching the mass
    coupling off (or the lift from twist) stabilises it."""
    a = aero_file(tmp_path, [0.0, 3.0], [0.1], [0.0])
    doc = {"line": {"n_spans": 1, "conductor": "drake", "ice_thickness_m": 0.0127, "span_m": 320.0, "sag_m": 9.0},
           "wind": {"speed_m_s": 4.0, "aero": a}, "run": {"t_end_s": 1.0},
           "torsion": {"ice_eccentricity_m": 0.005, "ice_angle_deg": 180.0, "GJ_N_m2": 10.0}}  # fmt: skip
    sc = parse_scenario(doc, "i")
    st, H, L = scales(sc)
    doc["torsion"]["GJ_N_m2"] = TorsionSection.build(sc).I * H / sc.line.m
    res = S.line_stability(parse_scenario(doc, "i"), 4)
    top = res.least_stable
    assert top.unstable and top.k == 2
    assert top.mechanism.startswith("inertial coupling")
    assert not any(m.mechanism.startswith(("Den Hartog", "torsional")) for m in res.modes)


def test_verdict_and_order(tmp_path):
    sc = wind_scenario(tmp_path, [0.0, -3.0], [1.0], 8.0, d=0.03, zeta=0.005, freq=0.369)
    res = S.line_stability(sc)
    rates = [m.growth_rate for m in res.modes]
    assert rates == sorted(rates, reverse=True)
    assert res.verdict().startswith("UNSTABLE: largest growth rate +")
    calm = S.line_stability(one_span(tmp_path, [0.0], [1.0], U=0.0, damping={"ratio": 0.01, "frequency_hz": 0.3}))
    assert calm.verdict().startswith("stable: largest growth rate -")
    assert calm.max_growth_rate == pytest.approx(-0.01 * 2 * math.pi * 0.3, rel=1e-9)  # c / (2 m) on every mode


def test_aero_sets_are_parsed_once_per_content(tmp_path):
    """load_aero caches by the file's bytes (a stability sweep loads a set twice a case): an edited file is new."""
    from solver.model.aero import load_aero

    p = aero_file(tmp_path, [0.0, 1.0], [1.0])
    assert load_aero(p) is load_aero(p)
    p = aero_file(tmp_path, [0.0, 2.0], [1.0])
    assert load_aero(p).cl == (0.0, 2.0)


def test_twist_damping_is_the_first_mode_of_the_longest_span_without_k_g(tmp_path):
    """c_th = 2 zeta I omega_th1, omega_th1 = (pi / L_max) sqrt(GJ / I) at the static tension: the time run's definition
    (docs section 1.2), with ice below the axis (k_g > 0) left out of it; in the modal rows (L_n / 2) c_th."""
    doc = {"line": {"conductor": "drake", "ice_thickness_m": 0.0127, "spans_m": [300.0, 400.0], "sag_m": 9.0},
           "torsion": {"GJ_N_m2": 159.0, "ice_eccentricity_m": 0.005, "ice_angle_deg": -90.0, "damping_ratio": 0.02},
           "run": {"t_end_s": 1.0}}  # fmt: skip
    sc = parse_scenario(doc, "d")
    ts = TorsionSection.build(sc)
    assert ts.k_g > 0.0
    st = solve_statics(sc.line)
    L = st.lengths * st.L
    gamma = 2 * 0.02 * math.pi / L.max() * math.sqrt(ts.GJ(st.static_tension_N) / ts.I)
    system = S.section_system(sc, 3)
    th = np.flatnonzero(system.dof == 2)
    np.testing.assert_allclose(np.diag(system.C0)[th], gamma * ts.I * 0.5 * L[system.span[th]], rtol=1e-12)


@pytest.mark.parametrize("name", ["line-sections", "phase-vertical", "bundle-coupled-pendulums", "shedding-thesis",
                                  "thesis-asym", "gallop-thesis-subcritical"])  # fmt: skip
def test_shipped_lines(name):
    """Every conductor and section: one mode per unknown (all underdamped here), spans numbered along the line inside
    their section, each section's static tension the run's (Forcing's), the least stable first."""
    from solver.scenario import load_scenario

    sc = load_scenario(name)
    K = 4
    res = S.line_stability(sc, K)
    names = [c.name for c in sc.conductors] or [""]
    expected_modes, tensions = 0, []
    for name_, one in zip(names, sc.conductor_scenarios, strict=True):
        first = 0
        for k, p in enumerate(one.sections):
            nd = 3 if one.torsion is not None else 2
            expected_modes += p.n_spans * K * nd
            mine = [m for m in res.modes if m.conductor == name_ and m.section == k + 1]
            assert all(first < m.span <= first + p.n_spans for m in mine)
            part = one.section_scenario(k)
            st = solve_statics(part.line)
            tensions.append(Forcing.build(part, st).equilibrium_tension() * st.T_ref)
            first += p.n_spans
    assert len(res.modes) == expected_modes
    assert res.static_tension_N == pytest.approx(tensions, rel=1e-12)
    rates = [m.growth_rate for m in res.modes]
    assert rates == sorted(rates, reverse=True)
    assert res.n_unstable == sum(1 for m in res.modes if m.unstable)
    top = S.line_stability(sc, K, names="top", top_only=True)  # the sweep's: the same least stable mode and count
    assert top.max_growth_rate == pytest.approx(res.max_growth_rate, rel=1e-12, abs=1e-15)
    assert top.n_unstable == res.n_unstable


def test_torsional_divergence(tmp_path):
    """C_M' > 0 beyond the twist's stiffness: Q d C_M' > I omega_th1^2 turns the first twist mode's root real and
    positive, lambda = (-c + sqrt(c^2 + 4 I (Q d C_M' - k))) / (2 I) per length (no force coefficients: the twist row
    alone), named divergence; the second mode (4x the stiffness) stays oscillatory."""
    I, d, zeta, cm1, U, GJ = 2e-3, 0.05, 0.01, 2.0, 10.0, 1600.0
    sc = one_span(tmp_path, [0.0], [0.0], [0.0, cm1], U=U, d=d,
                  torsion={"GJ_N_m2": GJ, "inertia_kg_m": I, "damping_ratio": zeta})  # fmt: skip
    st, H, L = scales(sc)
    Q, b = 0.5 * RHO * U * U * d, 0.5 * RHO * U * d
    k1 = GJ * (math.pi / L) ** 2
    assert Q * d * cm1 > k1 and Q * d * cm1 < 4 * k1
    c = 2 * zeta * I * math.pi / L * math.sqrt(GJ / I) + b * d * cm1 * d / 2  # c_th + b d C_M' R_t, R_t = d / 2
    expected = (-c + math.sqrt(c * c + 4 * I * (Q * d * cm1 - k1))) / (2 * I)
    res = S.line_stability(sc, 4)
    top = res.least_stable
    assert top.eigenvalue.imag == 0.0 and top.growth_rate == pytest.approx(expected, rel=1e-7)
    assert top.k == 1 and top.mechanism == "torsional (divergence: twist row alone unstable)"
    assert mode_of(res, 2, "theta").eigenvalue.imag > 0.0
