"""Every quantity a frame gives in SI units against a hand calculation (issue 19: the support pull was
T_ref T* dw without the factor eps, 35.6x too large on the thesis line). Both the numpy frame path
(`Simulation.frame`) and the compiled one (`solver.run.frame_nb`) are checked.

Hand calculations (thesis line: m = 1 kg/m, g = 9.8, EA = 2.156e7 N, D = 9 m, L the unstretched span):
static shape z = 4 D s (s - 1), horizontal tension H = m g L^2 / (8 D), slope at the ends dz/dx = +-4 D / L,
so each inner support carries m g L (half of each neighbouring span) = 2 H (4 D / L) (the pull's end slopes are
measured over strips next to the supports, `solver.model.cable.end_slopes`: exact for this linear slope, so
the value stays m g L); the static energy
of a span is m g integral z dx + H^2 L / (2 EA) = -2/3 m g D L + H^2 L / (2 EA).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gallop_viz.analysis.galloping import clamp_tensions
from solver import Simulation, simulate
from solver.scenario.parse import parse_scenario
from solver.schemes import kernels

M, G, EA, D, SPAN = 1.0, 9.8, 2.156e7, 9.0, 320.0
SHIPPED = Path(__file__).resolve().parents[3] / "solver" / "scenario" / "shipped"


def shipped(name: str) -> str:
    return (SHIPPED / f"{name}.toml").read_text()


@pytest.fixture(params=["numpy", "numba"])
def kind(request, monkeypatch):
    monkeypatch.setenv(kernels.ENV, request.param)
    return request.param


def first_frame(sc):
    sim = simulate(sc.with_overrides(t_end_star=1e-3, dt_star=1e-3, every_steps=1))
    return sim, next(iter(sim.frames()))


def steady(n_spans: int = 3):
    toml = shipped("thesis-steady")
    assert "n_spans = 2" in toml
    return parse_scenario(tomllib.loads(toml.replace("n_spans = 2", f"n_spans = {n_spans}")), "steady3")


def test_support_pull_at_rest_is_m_g_L(kind):
    sim, f = first_frame(steady(3))
    L = sim.statics.L
    assert f.support_pull_N.shape == (2,)
    # m g L = 3,140.6 N on the thesis line (MODEL.md section 2a), not 111,827 N
    np.testing.assert_allclose(f.support_pull_N, M * G * L, rtol=1e-6)
    assert abs(M * G * L - 3140.6) < 1.0


def test_tension_and_energy_of_the_static_state(kind):
    sim, f = first_frame(steady(3))
    L = sim.statics.L
    H = M * G * L**2 / (8.0 * D)
    assert f.tension_N == pytest.approx(H, rel=1e-4)
    # the frames integrate z with the trapezoid rule, exact for a parabola up to (h^2 / 12) [z'(1) - z'(0)]
    h = 1.0 / sim.scenario.numerics.cells_per_span
    E_span = M * G * D * L * (-2.0 / 3.0 + 8.0 * h * h / 12.0) + H**2 * L / (2.0 * EA)
    assert f.energy_J == pytest.approx(3 * E_span, rel=1e-6)


def test_positions_of_the_static_parabola(kind):
    sim, f = first_frame(steady(3))
    st = sim.statics
    L, eps, mu = st.L, st.eps, st.mu
    s = np.linspace(0.0, 1.0, sim.s.size)
    towers = SPAN * np.arange(4)
    for n in range(3):
        xyz = f.cable_xyz[n]
        np.testing.assert_allclose(xyz[:, 2], D * 4.0 * s * (s - 1.0), atol=1e-6 * D)
        np.testing.assert_allclose(xyz[:, 1], 0.0)
        # x = tower + L s + eps^2 L X*(s), X* = mu s - integral_0^s w^2 / 2 = mu s - 4/3 ((2 s - 1)^3 + 1)
        X = mu * s - 4.0 / 3.0 * ((2.0 * s - 1.0) ** 3 + 1.0)
        np.testing.assert_allclose(xyz[:, 0], towers[n] + L * s + eps**2 * L * X, atol=1e-6)
        assert xyz[-1, 0] == pytest.approx(towers[n + 1], abs=1e-6)  # the span ends on the next tower
    np.testing.assert_allclose(f.string_swing_deg, 0.0, atol=1e-9)
    np.testing.assert_allclose(f.string_end_xyz[:, 0], towers[1:3], atol=1e-6)


def test_clamp_tension_from_the_catenary_slope(kind):
    sim, f = first_frame(steady(3))
    L = sim.statics.L
    H = M * G * L**2 / (8.0 * D)
    span_T = np.full((1, 3), f.tension_N)
    clamp = clamp_tensions(f.cable_xyz[None], span_T)
    # H |dr/dx| at the end, slope 4 D / L; the end segment's secant differs by O(ds)
    assert clamp[0] == pytest.approx(H * math.sqrt(1.0 + (4.0 * D / L) ** 2), rel=2e-3)


def test_string_offset_swing_and_pull_of_unequal_spans(kind):
    """Span 1 at the static shape, span 2 at 0.8 of it, from rest. T* = S0 + (1/(2 N)) sum integral w^2
    = S0 + (4/3)(f1^2 + f2^2); X*(1; 1) = T* - 8/3 f1^2, so the clamp sits eps^2 L (X*(1; 1) - S0)
    = eps^2 L (4/3)(f2^2 - f1^2) along the line, swing asin(delta / a), lifted a - sqrt(a^2 - delta^2);
    the pull T_ref eps T* (4 f1 + 4 f2)."""
    toml = shipped("thesis-asym").replace("min_sag_m = 9.0", "factor = 1.0")
    sc = parse_scenario(tomllib.loads(toml.replace("min_sag_m = 0.0", "factor = 0.8")), "halves")
    sim, f = first_frame(sc)
    st = sim.statics
    f1, f2, a = 1.0, 0.8, 3.0
    T = st.S0 + 4.0 / 3.0 * (f1**2 + f2**2)
    # tolerances: the discrete integral of w^2 differs from 16/3 f^2 by O(ds^2), and T* here is a small
    # difference (0.33 of terms of about 2)
    assert T > 0.0
    assert f.tension_N == pytest.approx(T * st.T_ref, rel=2e-3)
    delta = st.eps**2 * st.L * 4.0 / 3.0 * (f2**2 - f1**2)
    assert f.string_end_xyz[0, 0] == pytest.approx(SPAN + delta, abs=2e-3 * abs(delta))
    assert f.string_end_xyz[0, 2] == pytest.approx(a - math.sqrt(a * a - delta * delta), rel=4e-3)
    assert f.string_swing_deg[0] == pytest.approx(math.degrees(math.asin(delta / a)), rel=2e-3)
    assert f.support_pull_N[0] == pytest.approx(st.T_ref * st.eps * T * 4.0 * (f1 + f2), rel=2e-3)


def test_section_tensions_are_the_strung_tensions(kind):
    toml = shipped("line-sections")
    data = tomllib.loads(toml)
    for key in ("wind", "damping"):
        data.pop(key)
    data["initial"] = {"factor": 1.0}
    sim, f = first_frame(parse_scenario(data, "sections-still"))
    np.testing.assert_allclose(f.section_tension_N, [28000.0, 32000.0, 28000.0], rtol=1e-3)
    assert f.tension_N == pytest.approx(32000.0, rel=1e-3)


def test_damping_loss_is_the_energy_lost_in_joules(kind):
    """Still air with damping only: E(t) = E(0) - damping loss, both in joules (the same energy scale);
    the scheme's own dissipation is that of the same run without damping (ader3: 1 % of the loss here)."""

    def lost(c: float) -> tuple[float, float, float]:
        toml = shipped("thesis-8m") + f"\n[damping]\ncoefficient_N_s_per_m2 = {c}\n"
        sc = parse_scenario(tomllib.loads(toml), "damped")
        frames = list(Simulation(sc.with_overrides(scheme="ader3", cfl=0.5, t_end_s=3.0, every_s=0.5)).frames())
        return frames[0].energy_J - frames[-1].energy_J, frames[-1].damping_loss_J, frames[-1].work_in_J

    damped, loss, work = lost(0.05)
    scheme_own, loss0, _ = lost(0.0)
    assert loss0 == 0.0 and work == 0.0
    assert loss > 0.0
    assert damped - scheme_own == pytest.approx(loss, rel=0.02)


def test_csv_and_mcap_carry_the_pull_in_newtons(tmp_path, capsys):
    """At the user-facing files: `gallop run --csv` (min_support_pull_N) and `--mcap` (support_pull_N)."""
    import csv

    from gallop_viz.cli.main import main
    from gallop_viz.recording.reader import open_recording

    L = simulate(steady(2)).statics.L
    out, rec = tmp_path / "run.csv", tmp_path / "run.mcap"
    assert main(["run", "thesis-steady", "--t-end", "0.1", "--no-progress", "--csv", str(out), "--mcap", str(rec)]) == 0
    capsys.readouterr()
    rows = list(csv.DictReader(out.open()))
    assert rows and all(float(r["min_support_pull_N"]) == pytest.approx(M * G * L, rel=1e-6) for r in rows)
    pulls = [m["support_pull_N"] for m in open_recording(rec).scalars]
    np.testing.assert_allclose(np.array(pulls, dtype=float), M * G * L, rtol=1e-6)
