"""The sine-Galerkin reference (solver/reference.py) and the modal scheme built on it.

What is checked: the by-parts tension formula and the analytic initial coefficients against
independent quadrature; the steady state stays steady to round-off; the truncated system conserves
its energy, also through slack phases (restart at every zero of T*); the tension's truncation error
falls like K^-3 (the z_k ~ k^-3 spectrum of the kinks); the modal scheme's RK4 converges at order 4
to the reference with the same modes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver import Simulation, load_scenario, solve_statics
from solver.errors import InputError
from solver.model.modes import ModalCable, project_sines
from solver.scenario import parse_scenario
from solver.verification.reference import reference_run, shape_coefficients

T8 = np.linspace(0.0, 2.0, 201)


def test_by_parts_tension_and_energy_match_quadrature():
    """integral w^2 and E from the closed forms equal direct Gauss quadrature of the series."""
    rng = np.random.default_rng(1)
    K = 12
    system = ModalCable(2, 0.82, K)
    z = rng.normal(size=(2, K)) / np.arange(1, K + 1) ** 2
    zt = rng.normal(size=(2, K)) / np.arange(1, K + 1)
    x, wq = np.polynomial.legendre.leggauss(400)
    s, wq = 0.5 * (x + 1.0), 0.5 * wq
    Y, v, w = system.nodes(z, zt, s, t_star=0.3)
    w2 = (w * w) @ wq
    assert np.allclose(system.w2_per_span(z), w2, rtol=1e-12, atol=1e-12)
    T = system.S0 + w2.sum() / 4.0
    Yt = v - 8.0 * system.mu * 0.3
    E = np.sum((0.5 * Yt * Yt + 8.0 * system.mu * Y) @ wq) + 0.5 * 2 * max(T, 0.0) ** 2
    assert math.isclose(system.energy(z, zt), E, rel_tol=1e-12)


def test_analytic_initial_coefficients_match_quadrature():
    sc = load_scenario("thesis-8m")
    st = solve_statics(sc.line)
    exact = shape_coefficients(sc.initial[0], st, 40)
    f = 8.0 / 9.0
    quad = project_sines(lambda s: (f - 1.0) * 4.0 * s * (s - 1.0), 40, panels=256)
    assert np.max(np.abs(exact - quad)) < 1e-13
    assert np.all(exact[1::2] == 0.0)  # even modes: the parabola is symmetric


def test_profile_shape_projects_like_the_analytic_one():
    """A user profile that samples a scaled parabola: its spline is that parabola, so the quadrature
    path must give the analytic coefficients."""
    base = load_scenario("thesis-8m")
    x = np.linspace(0.0, 320.0, 17)
    z = -8.0 * 4.0 * (x / 320.0) * (1.0 - x / 320.0)  # lowest point 8 m below the supports
    data = {
        "line": {"n_spans": 1},
        "initial": {"profile_x_m": list(x), "profile_z_m": list(z)},
        "run": {"t_end_star": 1.0, "every_steps": 1},
    }
    sc = parse_scenario(data, "profile")
    st = solve_statics(sc.line)
    coef = shape_coefficients(sc.initial[0], st, 60)
    exact = shape_coefficients(base.initial[0], solve_statics(base.line), 60)
    assert np.max(np.abs(coef - exact)) < 1e-11


def test_reference_keeps_steady_exactly_steady():
    sc = load_scenario("thesis-steady")
    ref = reference_run(sc, np.linspace(0.0, 10.0, 101), modes=64)
    mu = ref.statics.mu
    assert np.max(np.abs(ref.tension_star - mu)) < 1e-10
    assert np.max(np.abs(ref.z)) < 1e-10
    assert ref.energy_drift < 1e-12


def test_reference_conserves_energy_to_its_tolerance():
    ref = reference_run(load_scenario("thesis-8m"), np.linspace(0.0, 10.0, 201), modes=32)
    assert ref.energy_drift < 1e-9
    assert np.all(ref.tension_star > 0.0)  # no slack in the 8 m case (MODEL.md section 4)
    # T*(0) = S0 + f^2 (8/3) for the shape f P, f = 8/9 (the MODEL.md section 4 table gives 0.2624),
    # up to the truncated tail of the k^-3 spectrum (about 3e-6 at K = 32)
    st = ref.statics
    assert abs(ref.tension_star[0] - (st.S0 + (8.0 / 9.0) ** 2 * 8.0 / 3.0)) < 1e-5


@pytest.mark.parametrize("name", ["thesis-6m", "thesis-15m", "thesis-asym"])
def test_reference_slack_cases_finite_and_conservative(name):
    ref = reference_run(load_scenario(name), T8, modes=32)
    assert np.all(np.isfinite(ref.z)) and np.all(np.isfinite(ref.zt))
    assert np.all(np.isfinite(ref.tension_star)) and np.all(ref.tension_plus >= 0.0)
    slack = ref.tension_star <= 0.0
    assert slack.any(), "every one of these cases goes slack (MODEL.md section 4)"
    assert (~slack[np.argmax(slack) :]).any(), "the tension comes back after the slack phase"
    # energy is conserved through the slack phase: the restart at T* = 0 is exact
    assert ref.energy_drift < 1e-8


def test_truncation_error_falls_like_k_cubed():
    sc = load_scenario("thesis-8m")
    fine = reference_run(sc, T8, modes=128).tension_star
    runs = {K: reference_run(sc, T8, modes=K, estimate_truncation=K == 16) for K in (16, 32)}
    errs = [np.max(np.abs(runs[K].tension_star - fine)) for K in (16, 32)]
    order = math.log2(errs[0] / errs[1])
    assert 2.6 < order < 3.6, f"K^-3 tail expected, got order {order:.2f} ({errs})"
    # the K-vs-2K estimate is |T_16 - T_32|, within (1 +- 1/8) of T_16's true error for a K^-3 tail
    assert 0.8 * errs[0] < runs[16].truncation_star < 1.2 * errs[0]


def test_modal_scheme_converges_to_reference_at_rk4_order():
    """Same 32 modes in the scheme and the reference: the difference is RK4's, O(dt^4)."""
    sc = load_scenario("thesis-8m")
    ref = reference_run(sc, T8, modes=32)
    errs = []
    for dt in (0.01, 0.005):
        k = round(0.01 / dt)
        sim = Simulation(sc.with_overrides(scheme="modal", cells_per_span=32, dt_star=dt, every_steps=k, t_end_star=2))
        T = np.array([f.tension_star for f in sim.frames()])
        errs.append(np.max(np.abs(T - ref.tension_star)))
    order = math.log2(errs[0] / errs[1])
    assert errs[1] < 1e-5
    assert 3.5 < order < 4.6, f"RK4 expected, got order {order:.2f} ({errs})"


def test_modal_scheme_keeps_steady_steady_and_slack_safe():
    _, frames = _run("thesis-steady", scheme="modal", cells_per_span=40, cfl=0.8, t_end_star=10.0)
    T = np.array([f.tension_star for f in frames])
    assert np.max(np.abs(T - T[0])) < 1e-10
    for name in ("thesis-6m", "thesis-15m", "thesis-asym"):
        sim, frames = _run(name, scheme="modal", cells_per_span=40, cfl=0.8, t_end_star=10.0)
        assert frames[-1].t_star >= 10.0 - 1e-9 and sim.stats.slack_time_star > 0.0
        for f in frames:
            assert math.isfinite(f.tension_star) and math.isfinite(f.energy_star) and f.tension_N >= 0.0
            assert np.all(np.isfinite(f.cable_xyz))


def test_bad_reference_input():
    sc = load_scenario("thesis-8m")
    with pytest.raises(InputError):
        reference_run(sc, np.array([1.0, 0.5]))
    with pytest.raises(InputError):
        reference_run(sc, T8, modes=0)


def _run(name, **overrides):
    sim = Simulation(load_scenario(name).with_overrides(**overrides))
    return sim, list(sim.frames())


@pytest.mark.parametrize("cells", [40, 256])  # matrix products, and DST-I / DCT-I above 200 cells
def test_modal_scheme_node_values_equal_the_series(cells):
    from solver.schemes.modal import Modal

    rng = np.random.default_rng(2)
    scheme = Modal(2, cells, 0.82)
    scheme.z = rng.normal(size=(2, cells)) / np.arange(1, cells + 1) ** 3
    scheme.zt = rng.normal(size=(2, cells)) / np.arange(1, cells + 1) ** 2
    scheme.t_star = 0.7
    v, w = scheme.nodes()
    s = np.linspace(0.0, 1.0, cells + 1)
    _, v_ref, w_ref = scheme.system.nodes(scheme.z, scheme.zt, s, 0.7)
    assert np.max(np.abs(v - v_ref)) < 1e-12 and np.max(np.abs(w - w_ref)) < 1e-12


def test_reference_slack_events_between_output_times():
    """Zeros of T* with no output time between them: the restarts must still carry the state."""
    sc = load_scenario("thesis-6m")
    coarse = reference_run(sc, np.array([0.0, 2.0]), modes=16)
    fine = reference_run(sc, T8, modes=16)
    assert abs(coarse.tension_star[-1] - fine.tension_star[-1]) < 1e-8
    assert np.max(np.abs(coarse.z[-1] - fine.z[-1])) < 1e-8
