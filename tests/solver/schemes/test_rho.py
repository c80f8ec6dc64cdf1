"""A mass per length per span in the schemes (`CableScheme.set_rho`, docs/ice_shedding.md): the wave speed
sqrt(T*/rho), numpy and numba alike, and the refusal of the schemes that do not carry it."""

from __future__ import annotations

import numpy as np
import pytest

from solver.errors import InputError
from solver.model.cable import energy_star, reconstruct_Y, tension_star
from solver.model.shedding import static_tension_star
from solver.model.statics import LineParams, solve_statics
from solver.schemes import get, kernels, names

ST = solve_statics(LineParams())
MU, S0 = ST.mu, ST.S0
RHO = np.array([1.0, 4.0])
CARRY = ("upwind", "modal", "ader3")


def _run(name, monkeypatch, kernel, rho=RHO, cells=64, t_end=24.0, amp=0.02):
    """Two spans of mass ratios rho from their static state (one tension, docs/ice_shedding.md section 5) with
    a small two-loop mode added (it leaves the tension unchanged to first order); Y* at the quarter points."""
    monkeypatch.setenv(kernels.ENV, kernel)
    sch = get(name)(2, cells, MU)
    sch.set_rho(rho)
    T0 = static_tension_star(S0, (MU * rho) ** 2, np.ones(2))
    s = np.linspace(0.0, 1.0, cells + 1)
    Y0 = (4.0 * MU * rho / T0)[:, None] * s * (s - 1.0) + amp * np.sin(2.0 * np.pi * s)
    sch.init_state(Y0, np.zeros_like(Y0))
    dt = 0.5 * sch.ds_min / np.sqrt(T0)
    n = int(t_end / dt)
    T = tension_star(S0, sch.w2_per_span())
    Ts, quarter = [T], []
    for k in range(n):
        sch.step(T, k * dt, dt)
        T = tension_star(S0, sch.w2_per_span())
        Ts.append(T)
        w = sch.nodes()[1]
        quarter.append(reconstruct_Y(np.asarray(w), 1.0 / cells)[0][:, cells // 4])
    return np.array(Ts), np.array(quarter), dt, T0


def _frequency(x, dt):
    """The peak of the Hann-windowed, 16x zero-padded spectrum of x minus its mean, parabola-refined [1/t*]."""
    x = (x - x.mean()) * np.hanning(x.size)
    n = 16 * x.size
    a = np.abs(np.fft.rfft(x, n))
    k = int(np.argmax(a[1:])) + 1
    y0, y1, y2 = np.log(a[k - 1 : k + 2])
    return (k + 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)) / (n * dt)


@pytest.mark.parametrize("name", CARRY)
def test_four_times_the_mass_rings_at_half_the_frequency(name, monkeypatch):
    """Both spans hang at one tension T0*: the two-loop mode of span n has the frequency sqrt(T0* / rho_n)
    (one wavelength a span, c = sqrt(T*/rho)); rho = (1, 4) halves it."""
    Ts, q, dt, T0 = _run(name, monkeypatch, kernels.choice())
    f1, f2 = _frequency(q[:, 0], dt), _frequency(q[:, 1], dt)
    assert f2 / f1 == pytest.approx(0.5, rel=2e-3)
    assert f1 == pytest.approx(np.sqrt(T0), rel=5e-3)
    # the static tension of the unequal masses holds, less the mode's own int w^2: (2 pi amp)^2 / 4 = 0.2 %
    assert np.max(np.abs(Ts - T0)) < 4e-3 * T0


@pytest.mark.parametrize("name", names())
def test_numba_equals_numpy_with_rho(name, monkeypatch):
    if not kernels.numba_available():
        pytest.skip("numba not installed")
    Ta = _run(name, monkeypatch, "numpy", t_end=2.0)[0]
    Tb = _run(name, monkeypatch, "numba", t_end=2.0)[0]
    assert np.max(np.abs(Ta - Tb)) <= 1e-12 * np.max(np.abs(Ta))


@pytest.mark.parametrize("name", CARRY)
def test_rho_one_changes_nothing(name, monkeypatch):
    a = _run(name, monkeypatch, kernels.choice(), rho=np.ones(2), t_end=1.0)[0]
    monkeypatch.setenv(kernels.ENV, kernels.choice())
    sch = get(name)(2, 64, MU)
    s = np.linspace(0.0, 1.0, 65)
    Y0 = 4.0 * s * (s - 1.0) + 0.02 * np.sin(2.0 * np.pi * s) + np.zeros((2, 1))
    sch.init_state(Y0, np.zeros_like(Y0))
    dt = 0.5 * sch.ds_min / np.sqrt(MU)
    T, Ts = tension_star(S0, sch.w2_per_span()), []
    for k in range(a.size - 1):
        Ts.append(T)
        sch.step(T, k * dt, dt)
        T = tension_star(S0, sch.w2_per_span())
    assert np.array_equal(np.array(Ts + [T]), a)


def test_the_time_step_sees_the_lightest_span():
    sch = get("upwind")(3, 50, MU)
    sch.set_rho([1.0, 0.25, 4.0])
    assert sch.ds_min == pytest.approx(0.5 / 50, rel=1e-15)


def _energy(sch, T, t, rho):
    v, w = sch.nodes()
    ds = 1.0 / sch.cells
    return energy_star(np.asarray(v), reconstruct_Y(np.asarray(w), ds)[0], T, MU, t, ds, rho=rho)


def _drift(name, monkeypatch, cells, rho, t_end=4.0):
    """The largest |E - E0| over a run of two spans of mass ratios rho released from their static state with a
    smooth bump (sin^2 of the span: no kink at the supports), over the motion's energy E0 - E(static state)."""
    monkeypatch.setenv(kernels.ENV, kernels.choice())
    sch = get(name)(2, cells, MU)
    sch.set_rho(rho)
    T0 = static_tension_star(S0, (MU * rho) ** 2, np.ones(2))
    s = np.linspace(0.0, 1.0, cells + 1)
    Ys = (4.0 * MU * rho / T0)[:, None] * s * (s - 1.0)
    sch.init_state(Ys, np.zeros_like(Ys))
    E_static = _energy(sch, tension_star(S0, sch.w2_per_span()), 0.0, rho)
    Y0 = Ys + np.array([[0.3], [-0.2]]) * np.sin(np.pi * s) ** 2
    sch.init_state(Y0, np.zeros_like(Y0))
    T = tension_star(S0, sch.w2_per_span())
    E0 = _energy(sch, T, 0.0, rho)
    dt = 0.9 * sch.ds_min / np.sqrt(1.2 * T0)
    worst = 0.0
    for k in range(int(t_end / dt)):
        sch.step(T, k * dt, dt)
        T = tension_star(S0, sch.w2_per_span())
        worst = max(worst, abs(_energy(sch, T, (k + 1) * dt, rho) - E0))
    return worst / (E0 - E_static)


@pytest.mark.parametrize("name", ["ader3", "ader5"])
def test_ader_conserves_the_energy_with_rho(name, monkeypatch):
    """E = sum rho_n int ((1/2) Y*_t^2 + 8 mu Y*) + (Lambda / 2) T+^2 (docs/ice_shedding.md section 4): its
    drift falls with the grid (at second order: the energy's quadrature on the nodes is the trapezoid rule) as it
    does with equal masses. Measured (20 / 40 / 80 cells, % of the motion's energy): ader3 7.3 / 1.6 / 0.37 against
    3.4 / 0.63 / 0.12 with rho = 1; ader5 4.6 / 1.1 / 0.26 against 1.8 / 0.37 / 0.09; upwind (first order,
    dissipative) 74 / 53 / 34."""
    rho = np.array([1.0, 4.0])
    d = [_drift(name, monkeypatch, n, rho) for n in (20, 40)]
    ref = _drift(name, monkeypatch, 40, np.ones(2))
    assert d[1] < 0.3 * d[0]
    assert d[1] < 0.02 and d[1] < 4.0 * ref


def _forced(kernel, scheme, monkeypatch, rho=(0.7, 1.0)):
    """gallop-thesis-10ms (wind and damping) with span 1 at 0.7 of the mass for 6 s: T* after every frame."""
    from solver import Simulation, load_scenario

    monkeypatch.setenv(kernels.ENV, kernel)
    sc = load_scenario("gallop-thesis-10ms").with_overrides(scheme=scheme, cells_per_span=16, t_end_s=6.0, cfl=0.5)
    sim = Simulation(sc)
    sim.scheme.set_rho(np.tile(rho, 2))
    return np.array([f.tension_star for f in sim.frames()])


@pytest.mark.parametrize("scheme", ["upwind", "ader3", "ader2-eno"])
def test_forced_runs_with_rho_numba_equals_numpy(scheme, monkeypatch):
    """The sources over rho in the Strang kick (upwind) and in the ADER source predictor, compiled and numpy;
    and the mass does change the run."""
    if not kernels.numba_available():
        pytest.skip("numba not installed")
    a, b = _forced("numpy", scheme, monkeypatch), _forced("numba", scheme, monkeypatch)
    assert np.max(np.abs(a - b)) <= 1e-11 * np.max(np.abs(a))
    assert np.max(np.abs(a - _forced("numba", scheme, monkeypatch, (1.0, 1.0)))) > 1e-3


def test_a_scheme_without_rho_refuses_it():
    from solver.schemes.upwind import Upwind

    class Plain(Upwind):
        name = "plain"
        supports_rho = False

    sch = Plain(2, 20, MU)
    sch.set_rho([1.0, 1.0])  # the reference mass is every scheme's
    with pytest.raises(InputError, match="^scheme plain does not carry a mass per span \\(ice shedding\\)$"):
        sch.set_rho([1.0, 0.5])


@pytest.mark.parametrize("bad", [[1.0], [1.0, 0.0], [1.0, -2.0], [1.0, np.nan], [1.0, np.inf]])
def test_bad_rho_is_one_line(bad):
    with pytest.raises(InputError, match="rho must be 2 finite numbers > 0"):
        get("upwind")(2, 20, MU).set_rho(bad)


class _Points:
    """A scheme's source points and nothing else (`Forcing.kick` takes these)."""

    def __init__(self, kernel, rho):
        self.kernels, self.rho = kernel, np.tile(rho, 2)
        # rows: vertical spans 1, 2 (v = Y*_t + 8 mu t at t* = 2), across spans 1, 2 (b = 0); two points each
        self.v = np.array([[16.0 * MU + 0.3, 16.0 * MU - 0.1]] * 2 + [[0.3, 0.2]] * 2)
        self.wq = np.full((4, 2), 0.5)
        self.dv = None

    def source_points(self):
        return self.v.copy(), self.wq

    def add_at_points(self, dv):
        self.dv = dv


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_damping_kick_divides_by_the_mass_and_the_loss_is_the_kinetic_energy_lost(kernel):
    """A Strang kick of damping alone on spans of mass ratio rho: Y*_t' = -(c* / rho) Y*_t, so the velocity
    falls by the RK4 factor of x = c* tau / rho and the loss is the kinetic energy rho Y*_t^2 / 2 it took."""
    if kernel == "numba" and not kernels.numba_available():
        pytest.skip("numba not installed")
    from solver.model.forcing import Forcing

    rho = np.array([1.0, 4.0])
    f = Forcing(2, MU, S0, None, 0.0, 1.225, 0.03, 0.0, 0.5, 1.0, 1.0, 0.0, 0.0)
    pts = _Points(kernel, rho)
    t, tau = 2.0, 0.2
    yt = pts.v - f.vb_rate[:, None] * t  # velocities: z rows, then y rows
    work, loss = f.kick(pts, t, tau)
    x = np.tile(0.5 * tau / rho, 2)[:, None]
    factor = 1.0 - x + x**2 / 2.0 - x**3 / 6.0 + x**4 / 24.0
    assert pts.dv == pytest.approx((factor - 1.0) * yt, rel=1e-13)
    assert work == 0.0
    lost = np.sum(np.tile(rho, 2)[:, None] * 0.5 * yt**2 * (1.0 - np.exp(-2.0 * x)) * pts.wq)
    assert loss == pytest.approx(lost, rel=1e-4)


def _shed_at_rest(name, cells, t_end):
    """The thesis line at rest, half of span 1's mass shed at t* = 0 (`set_rho` after `init_state`): the tension
    history and the spans' mid-span Y*."""
    sch = get(name)(2, cells, MU)
    s = np.linspace(0.0, 1.0, cells + 1)
    Y0 = 4.0 * s * (s - 1.0) + np.zeros((2, 1))
    sch.init_state(Y0, np.zeros_like(Y0))
    sch.set_rho([0.5, 1.0])
    T = tension_star(S0, sch.w2_per_span())
    dt = 0.9 * sch.ds_min / np.sqrt(1.5 * MU)
    n = int(t_end / dt)
    Ts, mids = np.empty(n), np.empty((n, 2))
    for k in range(n):
        sch.step(T, k * dt, dt)
        T = tension_star(S0, sch.w2_per_span())
        Ts[k] = T
        mids[k] = reconstruct_Y(np.asarray(sch.nodes()[1]), 1.0 / cells)[0][:, cells // 2]
    return Ts, mids


def test_a_shed_line_settles_on_the_static_state_of_its_new_masses():
    """Upwind's own dissipation damps the jump: the late state is the closed form of docs/ice_shedding.md
    section 5 (11 382 N, sags 5.527 m and 11.053 m; the discrete static state is exact for it); on the way span 1
    overshoots: its middle rises above where it hung by more than the 3.47 m between its two static states."""
    from solver.model.shedding import shed_static_state

    Ts, mids = _shed_at_rest("upwind", 40, 300.0)
    new = shed_static_state(ST, np.array([0.5, 1.0]))
    late = slice(int(0.8 * Ts.size), None)
    assert Ts[late] == pytest.approx(new.T_uniform, rel=1e-6)
    assert -mids[late].mean(axis=0) * ST.y_scale_m == pytest.approx(new.sag_m, rel=1e-6)
    rise = (mids[:, 0].max() + 1.0) * ST.y_scale_m  # above the old rest position, Y* = -1 at mid-span
    assert 1.5 * (9.0 - new.sag_m[0]) < rise < 2.2 * (9.0 - new.sag_m[0])


@pytest.mark.parametrize("name", ["upwind", "ader3"])
def test_a_shedding_in_wind_keeps_the_velocity(name, monkeypatch):
    """v = Y*_t + b t*: when b changes at t_s (b' = 8 mu - f_z0 / rho'), `shift_v(jump(...).dv)` moves v so that
    Y*_t = v - b t* is the same before and after, at every node, the span ends (Y*_t = 0) included."""
    from types import SimpleNamespace

    from solver.model.shedding import jump, row_rates

    monkeypatch.setenv(kernels.ENV, kernels.choice())
    sch = get(name)(4, 20, MU)
    s = np.linspace(0.0, 1.0, 21)
    Y0 = 4.0 * s * (s - 1.0) + np.zeros((4, 1))
    sch.init_state(Y0, np.zeros_like(Y0))
    f = SimpleNamespace(mu=MU, fz0=0.3, fy0=-0.8, vb_rate=np.repeat([8.0 * MU - 0.3, 0.8], 2))
    sch.vb_rate = f.vb_rate
    t_s = 3.0
    sch.shift_v(f.vb_rate * t_s)  # the state at t_s: v = b t_s everywhere (at rest)
    sch.t_star = t_s
    before = np.asarray(sch.nodes()[0]) - f.vb_rate[:, None] * t_s
    rho = np.array([0.5, 1.0])
    b_new = row_rates(f, rho)
    sch.set_rho(np.tile(rho, 2))
    sch.shift_v(jump(t_s, f.vb_rate, b_new, np.ones(2), rho, np.zeros(2)).dv)
    sch.vb_rate = b_new
    after = np.asarray(sch.nodes()[0]) - b_new[:, None] * t_s
    assert after == pytest.approx(before, abs=1e-12)
    with pytest.raises(InputError, match="dv must be 4 numbers"):
        sch.shift_v(np.zeros(2))
