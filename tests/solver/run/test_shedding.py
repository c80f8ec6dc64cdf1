"""Ice shedding in a run (issue 20, part 5; solver/run/shedding_run.py): the mass per span changes at the first
step at or after t_s in the compiled and the per-step loop alike; the line settles on the static state of its new
masses, computed independently (full statics, solver/verification/shed_statics.py); the energy the ice takes is
booked with the damping loss; a conductor or a time before the shedding is untouched."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from solver.model.shedding import shed_static_state
from solver.run.sections import simulate
from solver.scenario import parse_scenario
from solver.scenario.shedding_list import ice_mass_kg_per_m
from solver.schemes import kernels
from solver.verification.shed_statics import section_after_shedding

#: The thesis conductor (1 kg/m bare, EA 2.156e7 N) with Hawk's diameter under 12.7 mm of glaze (docs/ice_shedding.md
#: section 6: m = 2.262 kg/m), strung at 9 m sag on two 320 m spans with 3 m strings.
LINE = """
name = "shed"
[line]
mass_kg_per_m = 1.0
EA_N = 2.156e7
diameter_m = 0.02179
ice_thickness_m = 0.0127
ice_density_kg_m3 = 917.0
span_m = 320.0
sag_m = 9.0
n_spans = 2
string_length_m = 3.0
[numerics]
scheme = "{scheme}"
cells_per_span = {cells}
[run]
t_end_s = {t_end}
every_s = 0.1
"""
DAMPED = "[damping]\nratio = {zeta}\nfrequency_hz = 0.3\n"
WIND = '[wind]\nspeed_m_s = 10.0\naero = "bare-circular"\n'  # drag only: a steady swing, no galloping
SHED = "[[ice_shedding]]\nspans = [{span}]\nt_s = {t_s}\nfraction = {fraction}\n"


def _scenario(scheme="upwind", cells=40, t_end=3.0, zeta=None, span=1, t_s=1.0, fraction=0.25, shed=True, wind=False):
    text = LINE.format(scheme=scheme, cells=cells, t_end=t_end) + (WIND if wind else "")
    text += DAMPED.format(zeta=zeta) if zeta else ""
    text += SHED.format(span=span, t_s=t_s, fraction=fraction) if shed else ""
    return parse_scenario(tomllib.loads(text), "shed")


def _frames(sc):
    sim = simulate(sc)
    return sim, list(sim.frames())


def test_shed_in_still_air_with_damping_settles_on_the_full_statics():
    """A quarter of span 1's ice shed (the strings swing 1.7 deg: the reduced model's uniform tension is within
    0.6 % of the full statics there, docs/ice_shedding.md section 6); 5 % damping: the late mean tension and both
    sags within 1 % of the independent reference, and the tension on the closed form the model settles on."""
    sc = _scenario(t_end=60.0, zeta=0.05)
    sim, fr = _frames(sc)
    t = np.array([f.t_s for f in fr])
    late = t > 48.0
    T = np.array([f.tension_N for f in fr])[late].mean()
    z = np.array([f.cable_xyz[:, :, 2] for f in fr])[late]
    sag = (0.5 * (z[:, :, 0] + z[:, :, -1]) - z[:, :, 20]).mean(axis=0)  # below the chord at mid-span
    m, ice = sc.line.m, ice_mass_kg_per_m(sc)
    ref = section_after_shedding([320.0, 320.0], 9.0, 3.0, sc.line.EA, sc.line.g, m, [m - 0.25 * ice, m])
    assert ref.swing_deg[0] < 3.0  # the small-swing case
    assert np.all(np.abs(T / ref.tension_N - 1.0) < 0.01)
    assert np.all(np.abs(sag / ref.sag_m - 1.0) < 0.01)
    assert sag[0] < 9.0 - 0.5 and sag[1] > 9.0  # the shed span rose, its neighbour sank
    closed = shed_static_state(sim.statics, [1.0 - 0.25 * ice / m, 1.0]).tension_N[0]
    assert T == pytest.approx(closed, rel=1e-4)
    assert sim.info().sheddings[0].static_tension_N == pytest.approx((closed,), rel=1e-12)
    # before the shedding the line hung at rest with the strung tension
    before = np.array([f.tension_N for f in fr])[t < 1.0]
    assert before == pytest.approx(sim.statics.static_tension_N, rel=1e-9)


@pytest.mark.parametrize(
    "scheme, zeta, wind",
    [("upwind", None, False), ("upwind", 0.05, False), ("ader3", 0.05, False), ("ader3", None, False),
     ("upwind", 0.05, True), ("ader3", 0.05, True)],
)  # fmt: skip
def test_numpy_and_compiled_loops_give_the_same_frames(scheme, zeta, wind, monkeypatch):
    if not kernels.numba_available():
        pytest.skip("numba not installed")
    sc = _scenario(scheme, t_end=2.5, zeta=zeta, t_s=1.03, wind=wind)
    out = {}
    for k in ("numpy", "numba"):
        monkeypatch.setenv(kernels.ENV, k)
        sim, fr = _frames(sc)
        out[k] = (sim.stats.step_changes, sim.stats.sheddings, fr)
    (ca, sa, a), (cb, sb, b) = out["numpy"], out["numba"]
    assert len(a) == len(b) and [f.step for f in a] == [f.step for f in b]
    assert len(ca) == len(cb) == 1 and "ice shedding" in ca[0][2] and ca[0][2] == cb[0][2]  # the step cut once
    assert ca[0][:2] == pytest.approx(cb[0][:2], rel=1e-12)
    assert sa[0][2] == pytest.approx(sb[0][2], rel=1e-12) and sa[0][3] == pytest.approx(sb[0][3], rel=1e-9)
    assert sa[0][2] >= 1.03 and sa[0][2] < 1.03 + sim.dt_s * 2 + 1e-9  # the first step at or after t_s
    for x, y in zip(a, b, strict=True):
        assert x.t_s == pytest.approx(y.t_s, rel=1e-12)
        assert x.tension_N == pytest.approx(y.tension_N, rel=1e-10)
        assert np.max(np.abs(x.cable_xyz - y.cable_xyz)) < 1e-8
        assert x.energy_J == pytest.approx(y.energy_J, rel=1e-9, abs=1e-6)
        assert x.damping_loss_J == pytest.approx(y.damping_loss_J, rel=1e-9, abs=1e-6)
    # the shedding changed the run: it differs from the unshed run after the event only
    _, plain = _frames(_scenario(scheme, t_end=2.5, zeta=zeta, shed=False, wind=wind))
    assert all(np.array_equal(p.cable_xyz, x.cable_xyz) for p, x in zip(plain, b, strict=False) if x.t_s < 1.03)
    assert max(abs(p.tension_N - x.tension_N) for p, x in zip(plain, b, strict=False)) > 100.0


def test_the_ice_takes_its_energy_and_the_balance_carries_over():
    """Shed from rest in still air without damping: the ice takes its potential energy, by hand
    (rho - rho') int 8 mu Y0 ds = -(16/3) mu (rho - rho') on a span at rest (scaled; negative: it hung below the
    attachments), so E jumps up by as much and E - E0 + (damping loss with the ice) stays where it was (ader3
    conserves energy)."""
    sc = _scenario("ader3", cells=40, t_end=4.0, fraction=1.0, t_s=1.0)
    sim, fr = _frames(sc)
    st = sim.statics
    d_rho = ice_mass_kg_per_m(sc) / sc.line.m
    by_hand = -(16.0 / 3.0) * st.mu * d_rho * st.energy_scale_J
    took = sim.stats.sheddings[0][3]
    assert took == pytest.approx(by_hand, rel=2e-3)
    E = np.array([f.energy_J for f in fr])
    loss = np.array([f.damping_loss_J for f in fr])
    t = np.array([f.t_s for f in fr])
    after = t > sim.stats.sheddings[0][2] + 1e-9
    assert np.all(loss[~after] == 0.0) and np.all(loss[after] == took)
    assert E[after][0] - E[~after][-1] == pytest.approx(-took, rel=0.02)  # the energy of the jump
    balance = E - E[0] + loss
    assert np.max(np.abs(balance)) < 0.01 * abs(took)


def test_one_conductor_sheds_the_other_runs_as_without():
    """Two conductors on the same towers: B sheds span 2; A's frames are those of a run without any shedding, bit
    for bit, and B's only after the event; the info names B's rows and section."""
    text = LINE.format(scheme="upwind", cells=20, t_end=2.0) + (
        '[[conductor]]\nname = "A"\nattach_z_m = 4.5\n[[conductor]]\nname = "B"\n'
    )
    shed = text + '[[ice_shedding]]\nconductor = "B"\nspans = [2]\nt_s = 0.5\nfraction = 1.0\n'
    a = list(simulate(parse_scenario(tomllib.loads(text), "x")).frames())
    sim = simulate(parse_scenario(tomllib.loads(shed), "x"))
    b = list(sim.frames())
    ev = sim.info().sheddings[0]
    assert (ev.conductor, ev.spans, ev.rows, ev.sections) == ("B", (2,), (3,), (1,))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.cable_xyz[:2], y.cable_xyz[:2])  # A's two spans
        if y.t_s < 0.5:
            assert np.array_equal(x.cable_xyz, y.cable_xyz)
    assert np.max(np.abs(b[-1].cable_xyz[3, :, 2] - a[-1].cable_xyz[3, :, 2])) > 0.5  # B's span 2 moved
    assert np.all(np.isfinite([f.clearance_m for f in b]))


def test_shed_in_wind_settles_on_the_static_state_under_wind_and_keeps_the_balance():
    """In wind the boundary rate b = 8 mu - f_z0 / rho changes and v shifts with it (the velocity carries over).
    A quarter of span 1's ice shed under a steady 10 m/s drag with 5 % damping: the late mean tension is the root
    of T^2 (T - S0) = (8/3) sum |Q_n|^2 lambda_n^3 / Lambda with Q_n = (mu rho_n - f_z0 / 8, -f_y0 / 8) (docs
    section 5, by hand here), both spans blown aside alike (the same drag per length), the shed one sagging less;
    and (ader3) E - E0 - work in + damping loss carries over the shedding."""
    sc = _scenario(t_end=60.0, zeta=0.05, wind=True)
    sim, fr = _frames(sc)
    st, f = sim.statics, sim.forcing
    rho = np.array([1.0 - 0.25 * ice_mass_kg_per_m(sc) / sc.line.m, 1.0])
    load2 = (st.mu * rho - f.fz0 / 8.0) ** 2 + (f.fy0 / 8.0) ** 2
    r = (8.0 / 3.0) * load2.sum() / 2.0
    roots = np.roots([1.0, -st.S0, 0.0, -r])
    T_hand = max(x.real for x in roots if abs(x.imag) < 1e-12) * st.T_ref
    t = np.array([x.t_s for x in fr])
    late = t > 48.0
    assert np.array([x.tension_N for x in fr])[late].mean() == pytest.approx(T_hand, rel=1e-5)
    assert sim.info().sheddings[0].static_tension_N[0] == pytest.approx(T_hand, rel=1e-10)
    mid = np.array([x.cable_xyz[:, 20] for x in fr])[late].mean(axis=0)  # (spans, xyz) at mid-span
    assert mid[0, 1] == pytest.approx(mid[1, 1], rel=1e-3) and mid[0, 1] > 1.0  # blown aside alike
    assert mid[0, 2] > mid[1, 2] + 0.5  # the shed span hangs higher
    sc3 = _scenario("ader3", t_end=4.0, zeta=0.05, wind=True, fraction=1.0)
    sim3, fr3 = _frames(sc3)
    bal = np.array([x.energy_J - x.work_in_J + x.damping_loss_J for x in fr3])
    took = sim3.stats.sheddings[0][3]
    assert np.max(np.abs(bal - bal[0])) < 2e-3 * abs(took)
