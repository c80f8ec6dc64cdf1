"""The twist in a run (issue 21; docs/torsion.md section 7 items 1, 2, 5, 6, 7, 8): torsional frequencies of a span
from the frames, GJ -> infinity gives today's run, energy balance with eccentric ice and a moment, the splitting's
order, bundles and pendulums. Expected numbers are closed forms (docs/torsion.md), not earlier runs."""

import math

import numpy as np
import pytest

from solver import simulate
from solver.model.statics import unstretched_length
from solver.model.twist_modes import Pendulum, SpanModes
from solver.scenario import parse_scenario

GJ, INERTIA = 159.0, 2.0e-4


def doc(**kw):
    d = {
        "line": {"n_spans": 2, "conductor": "drake", "span_m": 320.0, "sag_m": 9.0},
        "initial": {"perturb_twist_deg": 1.0},
        "numerics": {"scheme": "upwind", "cells_per_span": 40, "cfl": 0.9},
        "run": {"t_end_s": 60.0, "every_steps": 1},
        "torsion": {"GJ_N_m2": GJ, "inertia_kg_m": INERTIA},
    }
    d.update(kw)  # whole tables
    return d


def peak_hz(t: np.ndarray, x: np.ndarray) -> float:
    """The dominant frequency of x(t) (uniform t): Hann-windowed FFT zero-padded 64 times, its highest bin."""
    dt = t[1] - t[0]
    x = (x - x.mean()) * np.hanning(x.size)
    n = 64 * x.size
    spec = np.abs(np.fft.rfft(x, n))
    return float(np.argmax(spec[1:]) + 1) / (n * dt)


def run(d):
    return list(simulate(parse_scenario(d, "twist")).frames())


def test_torsional_frequencies_of_a_span_are_k_over_2L_sqrt_GJ_over_I():
    sc = parse_scenario(doc(), "twist")
    sim = simulate(sc)
    sim.twist.a[0, 2] = math.radians(0.5)  # mode 3 too: mid-span is an antinode of the odd modes
    frames = list(sim.frames())
    t = np.array([f.t_s for f in frames])
    mid = np.array([f.twist_mid_deg for f in frames])
    L = unstretched_length(sc.line)  # the model's span length, not S: L / S - 1 = 0.146 % here
    c = math.sqrt(GJ / INERTIA)
    f1 = peak_hz(t, mid)
    assert f1 == pytest.approx(c / (2.0 * L), rel=1e-3)
    assert abs(f1 / (c / (2.0 * 320.0)) - 1.0) > 1e-3  # with S it would miss
    x = (mid - mid.mean()) * np.hanning(mid.size)
    spectrum = np.abs(np.fft.rfft(x, 64 * mid.size))
    freqs = np.fft.rfftfreq(64 * mid.size, t[1] - t[0])
    band = (freqs > 2.0 * f1) & (freqs < 4.0 * f1)
    f3 = float(freqs[band][np.argmax(spectrum[band])])
    assert f3 == pytest.approx(3.0 * c / (2.0 * L), rel=1e-3)
    assert max(f.twist_max_deg for f in frames) == pytest.approx(1.0, abs=0.51)


def test_infinite_GJ_gives_the_run_without_twist():
    wind = {"speed_m_s": 10.0, "alpha0_deg": 40.0, "aero": "iced-crescent-illustrative"}
    base = doc(wind=wind, run={"t_end_s": 10.0, "every_s": 1.0}, initial={"perturb_z_m": 1.0, "perturb_loops": 2})
    base["line"] |= {"ice_thickness_m": 0.0127}
    base["damping"] = {"ratio": 0.005, "frequency_hz": 0.37}
    plain = {k: v for k, v in base.items() if k != "torsion"}
    plain["initial"] = {"perturb_z_m": 0.5, "perturb_loops": 2}
    stiff = base | {"torsion": {"GJ_N_m2": 1e12, "inertia_kg_m": INERTIA}}
    stiff["initial"] = dict(plain["initial"])
    a, b = run(plain), run(stiff)
    assert len(a) == len(b)
    swing = max(np.ptp(f.cable_xyz[..., 2]) for f in a)
    assert swing > 1.0  # the line gallops: the comparison means something
    for fa, fb in zip(a, b, strict=True):
        assert fb.tension_N == pytest.approx(fa.tension_N, rel=1e-9)
        np.testing.assert_allclose(fb.cable_xyz, fa.cable_xyz, rtol=0, atol=1e-7)
        assert fb.twist_max_deg < 1e-6


def iced(scheme: str, cells: int, e: float, dt: float | None = None, t_end: float = 20.0, perturb_z: float = 0.5):
    d = doc(
        initial={"perturb_z_m": perturb_z, "perturb_loops": 1, "perturb_twist_deg": 2.0},
        numerics={"scheme": scheme, "cells_per_span": cells} | ({"dt_s": dt} if dt else {"cfl": 0.9}),
        run={"t_end_s": t_end, "every_s": 0.5},
        wind={"speed_m_s": 10.0, "alpha0_deg": 40.0},
        damping={"ratio": 0.01, "frequency_hz": 0.37},
    )
    d["line"] |= {"ice_thickness_m": 0.0127}
    d["torsion"] = {"GJ_N_m2": GJ, "inertia_kg_m": INERTIA, "ice_eccentricity_m": e, "damping_ratio": 0.01, "modes": 12}
    return d


def test_energy_balance_with_eccentric_ice_and_a_moment_closes_as_the_grid_is_refined():
    errs, scale = [], 0.0
    for cells in (20, 40):
        frames = run(iced("ader3", cells, 0.002, t_end=10.0))
        first, last = frames[0], frames[-1]
        assert max(f.twist_max_deg for f in frames) > 1.0  # the twist took part
        balance = [(f.energy_J - first.energy_J) - (f.work_in_J - f.damping_loss_J) for f in frames]
        errs.append(float(np.max(np.abs(balance))))  # E - E0 = work in - damping loss at every frame
        scale = abs(last.work_in_J) + last.damping_loss_J
    assert scale > 300.0
    assert errs[1] < 0.05 * scale
    assert errs[1] < errs[0] / 3.0  # second order: the splitting and the scheme (ader3 runs Strang here)


@pytest.mark.parametrize("e", [0.0, 0.005])
def test_halving_the_step_divides_the_twist_error_by_about_four(e):
    # the cable starts at rest in its static state under wind (no perturbation): the twist moves it through the
    # lift; ader3 on a fixed grid (docs/torsion.md section 3: A(h/2) B(h) A(h/2) is second order)
    mid = {}
    for dt in (0.02, 0.01, 0.005, 0.0025):
        mid[dt] = run(iced("ader3", 20, e, dt=dt, t_end=2.0, perturb_z=0.0))[-1].twist_mid_deg
    # second order against the finest: (h^2 - h_ref^2) ratios 4.2 and 5.0; first order would give 2.3 and 3.0
    err = [abs(mid[dt] - mid[0.0025]) for dt in (0.02, 0.01, 0.005)]
    assert err[0] / err[1] > 3.5 and err[1] / err[2] > 3.5


def bundle_doc(**kw):
    d = doc(**kw)
    d["line"] |= {"bundle": {"subconductors": 4, "spacing_m": 0.45}, "span_m": 320.0}
    return d


def test_bundle_twists_near_its_vertical_frequency_as_the_equivalent_section_says():
    sc = parse_scenario(bundle_doc(), "bundle")
    sim = simulate(sc)
    H = sim.T0 * sim.statics.T_ref
    ts = sim.twist.ts
    # docs/torsion.md section 4: GJ_b = (H / n) sum r^2 + sum GJ_i, I_b = sum m_s r^2 + sum I_i
    r2 = 0.45**2 / 2.0
    assert ts.GJ(H) == pytest.approx(H / 4.0 * 4.0 * r2 + 4.0 * GJ, rel=1e-12)
    assert ts.GJ(1.2 * H) - ts.GJ_own == pytest.approx(1.2 * (ts.GJ(H) - ts.GJ_own), rel=1e-12)
    assert ts.I == pytest.approx(4.0 * (sc.line.m / 4.0) * r2 + 4.0 * INERTIA, rel=1e-12)
    m_s = sc.line.m / 4.0
    a = 4.0 * 4.0 * GJ / (H * 4.0 * r2)
    b = 4.0 * INERTIA / (m_s * 4.0 * r2)
    ratio = math.sqrt(ts.GJ(H) / ts.I) / math.sqrt(H / sc.line.m)
    assert ratio == pytest.approx(math.sqrt((1.0 + a) / (1.0 + b)), rel=1e-12)
    assert 1.0 < ratio < 1.1  # within 10 % of the cable's: the reason bundles gallop by coupling
    frames = list(sim.frames())
    t = np.array([f.t_s for f in frames])
    L = unstretched_length(sc.line)
    f_z1 = math.sqrt(H / sc.line.m) / (2.0 * L)  # the one-loop taut-string mode of the same k
    f_th1 = peak_hz(t, np.array([f.twist_mid_deg for f in frames]))
    assert f_th1 / f_z1 == pytest.approx(ratio, rel=5e-3)


def test_pendulum_shifts_the_span_it_hangs_on():
    d = bundle_doc(run={"t_end_s": 60.0, "every_steps": 2})
    L = 320.0
    d["pendulum"] = [{"span": 1, "position_m": 0.5 * L, "mass_kg": 20.0, "arm_m": 0.5}]
    sc = parse_scenario(d, "pendulum")
    sim = simulate(sc)
    ts, H = sim.twist.ts, sim.T0 * sim.statics.T_ref
    Lu = unstretched_length(sc.line)
    K = sim.twist.K
    expected = SpanModes(Lu, K, ts.I, (Pendulum(0.5 * Lu, 20.0 * 0.25, 20.0 * 9.8 * 0.5),))
    f_exp = expected.frequencies_hz(ts.GJ(H), 0.0)[0]
    bare = math.sqrt(ts.GJ(H) / ts.I) / (2.0 * Lu)
    assert f_exp > 1.15 * bare  # 20 kg on 0.5 m detunes the bundle (docs section 5: 1.033 -> 1.266)
    frames = list(sim.frames())
    t = np.array([f.t_s for f in frames])
    assert peak_hz(t, np.array([f.twist_mid_deg for f in frames])) == pytest.approx(f_exp, rel=2e-3)


def test_numpy_and_numba_kernels_give_the_same_twisting_run(monkeypatch):
    from solver import load_scenario
    from solver.schemes import kernels

    out = []
    for choice in ("numpy", "numba"):
        monkeypatch.setenv(kernels.ENV, choice)
        sc = load_scenario("bundle-coupled").with_overrides(t_end_s=10.0, cells_per_span=12)
        out.append(np.array([[f.tension_N, *f.twist_deg] for f in simulate(sc).frames()]))
    assert np.abs(out[0][:, 1]).max() > 0.5  # the twist moved
    np.testing.assert_allclose(out[1][:, 0], out[0][:, 0], rtol=1e-12)
    np.testing.assert_allclose(out[1][:, 1:], out[0][:, 1:], rtol=0, atol=1e-12)
