"""Slack starts (issue 19, "the model's edges"): energy made at the snap, blow-ups, and the step re-chosen.

The continuous model conserves E (MODEL.md section 3), through slack and snaps. Before: at 100 cells and
CFL 0.9 upwind raised E above E0 by up to 5.1 % of the motion's energy, ader2 by 89 %, ader4 by 33 %, and
ader5 and modal blew up ("reduce the time step"). Goal: every scheme offered for a cable released slack
stays within 1 % at every frame of a free run at the default settings; the others are refused with one
line that names the ones to use; a tension that outruns the step cuts the step instead of aborting.
"""

from __future__ import annotations

import numpy as np
import pytest

from gallop_viz.cli.main import main
from solver import Simulation, load_scenario
from solver.run import slack_study
from solver.schemes import get, names
from tests.solver.scenario.test_bad_input import assert_one_line_error

OFFERED = [n for n in names() if get(n).slack_start]
REFUSED = [n for n in names() if not get(n).slack_start]
CASES = slack_study.cases()


def test_the_refused_are_the_high_order_fixed_stencils():
    assert REFUSED == ["ader3", "ader4", "ader4-r2", "ader5"]
    assert {"upwind", "modal", "ader2", "ader3-eno"} <= set(OFFERED)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", OFFERED)
def test_offered_schemes_make_no_energy_on_slack_starts(scheme):
    """At 100 cells and CFL 0.9 (the default step), to t* = 10, at every step's frame."""
    rises = {}
    for name, sc in CASES.items():
        rise, sim = slack_study.energy_rise(sc, scheme)
        assert sim.stats.steps > 0 and np.isfinite(rise)
        rises[name] = rise
    assert max(rises.values()) <= slack_study.GOAL, {k: f"{100 * v:.2f} %" for k, v in rises.items()}


@pytest.mark.parametrize("scheme", REFUSED)
def test_refused_schemes_say_which_to_use(tmp_path, capsys, scheme):
    code = main(["run", "thesis-6m", "--scheme", scheme, "--no-progress", "--csv", str(tmp_path / "a.csv")])
    _, err = capsys.readouterr()
    assert code == 2
    assert_one_line_error(code, err, f"scheme {scheme} is not offered for a cable released slack", "modal", "upwind")
    assert not (tmp_path / "a.csv").exists()


def test_a_taut_start_still_runs_the_refused_schemes_and_cuts_the_step_at_the_slack():
    """thesis-15m starts taut (T* = 5.56) and goes slack at t ~ 0.44 s: ader5 runs; the step is cut there to the
    slack CFL, every frame before is that of the uncut run bit for bit, every frame after keeps its time."""
    over = dict(scheme="ader5", cells_per_span=50, cfl=0.9, t_end_s=2.0, every_steps=2)
    sc = load_scenario("thesis-15m").with_overrides(**over)
    sim = Simulation(sc)
    dt0, every0 = sim.dt_star, sim.every_steps
    frames = [f for b in sim.batches() for f in b.frames()]
    (t_cut, dt_new, why), *rest = sim.stats.step_changes
    assert not rest and "slack" in why and t_cut == pytest.approx(sim.stats.slack_intervals_star[0][0])
    m = round(dt0 / dt_new)
    assert (
        m >= 2
        and dt_new == pytest.approx(dt0 / m, rel=1e-15)
        and np.sqrt(sim.tension_bound_star) * dt_new / sim.scheme.ds_min <= 0.3 * (1 + 1e-9)
    )
    t = np.array([f.t_star for f in frames])
    assert np.allclose(t[:-1], every0 * dt0 * np.arange(t.size - 1), rtol=1e-12, atol=0.0)

    class NoCut(type(sim.scheme)):
        slack_cfl = 1.0

    uncut = Simulation(sc)
    uncut.scheme.__class__ = NoCut
    before = [f for b in uncut.batches() for f in b.frames() if f.t_star <= t_cut]
    assert not uncut.stats.step_changes and len(before) > 5
    for a, b in zip(before, frames, strict=False):
        assert a.tension_star == b.tension_star and np.array_equal(a.cable_xyz, b.cable_xyz)


def test_numpy_and_compiled_loops_cut_alike(monkeypatch):
    """The per-step numpy loop (the reference) takes the same cuts at the same steps as the compiled one."""
    from solver.schemes import kernels

    sc = load_scenario("thesis-15m").with_overrides(scheme="upwind", cells_per_span=20, cfl=0.9, t_end_s=3.0)
    out = []
    for k in ("numba", "numpy"):
        monkeypatch.setenv(kernels.ENV, k)
        sim = Simulation(sc)
        frames = list(sim.frames())
        out.append((np.array([(f.t_star, f.tension_star) for f in frames]), sim.stats.step_changes, sim.stats.steps))
    (a, b), (sa, sb) = (out[0][1], out[1][1]), (out[0][2], out[1][2])
    assert a and len(a) == len(b) and sa == sb
    for (t1, dt1, w1), (t2, dt2, w2) in zip(a, b, strict=True):
        assert (t1, dt1, w1) == (pytest.approx(t2, rel=1e-12), pytest.approx(dt2, rel=1e-12), w2)
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-9, atol=1e-12)


def test_a_slack_release_cuts_the_step_before_the_first_frame(capsys):
    """A cable released slack runs from t = 0 at the slack CFL; the header (RunInfo) and summary say so."""
    sim = Simulation(load_scenario("thesis-6m").with_overrides(scheme="modal", cfl=0.9))
    assert sim.stats.step_changes[0][0] == 0.0 and sim.info().dt_star == sim.dt_star
    assert main(["run", "thesis-6m", "--scheme", "modal", "--cfl", "0.9", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "step         cut at t = 0.000 s" in out and "slack: c dt/ds <= 0.3" in out


def test_the_summary_says_when_a_scheme_made_energy(capsys):
    """ader5 at 20 cells on thesis-15m (taut start, then slack) raises E by ~10 % of the motion's energy: the
    summary has the rise and a check line naming what to do; the sound default run has neither."""
    argv = ["run", "thesis-15m", "--scheme", "ader5", "--cells-per-span", "20", "--cfl", "0.9", "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    rise = float(out.split("energy rise  largest ")[1].split("(")[1].split(" %")[0])
    assert rise > 1.0 and "check        the scheme made" in out and "--scheme modal" in out
    assert main(["run", "thesis-15m", "--cells-per-span", "20", "--no-progress"]) == 0
    assert "check " not in capsys.readouterr().out
