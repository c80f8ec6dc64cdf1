"""The fast ader3 kernels (`solver/schemes/ader3_nb.py`, the step as a linear map) against the general
numba kernels (`ader_nb`, `Ader.fast` False) and the numpy reference: same runs to round-off.

Full thesis runs through the compiled run driver (`compiled_loop.run`): tension at every frame, cable positions,
tension extremes, slack intervals and unloaded supports; slack phases (thesis-15m, thesis-6m); unequal
spans (a cell size per row); the 3-D layout (2 N rows, each with its boundary rate, Lambda = N) with wind
by Strang splitting through `Ader.step`; and the kernels called directly on a 3-D state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.schemes import ader
from tests.fast_kernels import advance, compare_runs, make_sim

#: kernel comparisons on slack starts, for every scheme (`gallop run` refuses some there)
pytestmark = pytest.mark.usefixtures("allow_slack_starts")

pytest.importorskip("numba")

#: Relative agreement of tension histories and states (only the order of sums differs).
RTOL = 1e-11


def _sim(monkeypatch, sc, which: str) -> Simulation:
    return make_sim(monkeypatch, sc, which)


def _compare(monkeypatch, sc, ref: str = "general", rtol: float = RTOL) -> Simulation:
    return compare_runs(monkeypatch, sc, ref, rtol)


def test_full_thesis_8m_run_against_general_kernels(monkeypatch):
    sc = load_scenario("thesis-8m").with_overrides(scheme="ader3", cells_per_span=60, every_steps=10)
    sim = _compare(monkeypatch, sc)
    assert sim.scheme.t_star == sim.n_steps * sim.dt_star  # the driver leaves the scheme's clock at the end


def test_thesis_8m_against_numpy(monkeypatch):
    sc = load_scenario("thesis-8m").with_overrides(scheme="ader3", cells_per_span=20, t_end_s=8.0, every_steps=20)
    _compare(monkeypatch, sc, ref="numpy")


@pytest.mark.parametrize("case", ["thesis-15m", "thesis-6m"])
def test_slack_cases(monkeypatch, case):
    """thesis-15m goes slack and unloads a support; thesis-6m starts slack (T* <= 0: c = 0, no T', T'')."""
    sc = load_scenario(case).with_overrides(scheme="ader3", cells_per_span=40, every_steps=25)
    sim = _compare(monkeypatch, sc)
    assert sim.stats.slack_intervals_star
    if case == "thesis-15m":
        assert sim.stats.unloaded_events


def test_unequal_spans(monkeypatch):
    """Three spans of different lengths: one cell size per row, Lambda the sum of the lengths."""
    sc = load_scenario("thesis-8m")
    line = dataclasses.replace(sc.line, spans_m=(300.0, 340.0, 280.0))
    sc = dataclasses.replace(sc, line=line, initial=(sc.initial[0],) * 3)
    sc = sc.with_overrides(scheme="ader3", cells_per_span=30, t_end_s=10.0, every_steps=20)
    sim = _compare(monkeypatch, sc)
    ds = sim.scheme.ds_rows
    assert np.ptp(ds) > 0.05 * ds.max() and sim.scheme.tension_spans != 3


class _PerStep(ader.registered()[3]):
    """ader3 stepped one by one through `step` (a subclass that changes `step`: no compiled run loop)."""

    def step(self, T, t_star, dt_star):
        super().step(T, t_star, dt_star)


def test_3d_wind_strang_through_step(monkeypatch):
    """gallop-thesis-10ms shortened: 2 N rows with their own boundary rates, wind and damping by Strang
    splitting around `Ader.step` (the per-step loop of `Simulation.frames`)."""
    assert _PerStep.name == "ader3"
    monkeypatch.setattr(_PerStep, "source_method", "strang")
    monkeypatch.setattr("solver.schemes.get", lambda name: _PerStep)
    sc = load_scenario("gallop-thesis-10ms").with_overrides(cells_per_span=20, t_end_s=6.0)
    sim = _compare(monkeypatch, sc)
    assert sim.scheme.v.shape[0] == 2 * sim.scenario.line.n_spans
    assert np.ptp(sim.scheme._rates()) > 0.0


def test_kernels_on_a_3d_state(monkeypatch):
    """`ader3_nb.run_step` against `ader_nb.run_step` through the run driver from a 3-D state (2 N rows, one
    boundary rate per row, Lambda = N) after some wind, without the sources: tensions, states, frame."""
    sim = _sim(monkeypatch, load_scenario("gallop-thesis-10ms").with_overrides(cells_per_span=20, t_end_s=4.0), "fast")
    list(sim.frames())
    s = sim.scheme
    v0, w0 = s.v.copy(), s.w.copy()
    out = []
    for fast in (True, False):
        s.v[:], s.w[:], s.fast = v0, w0, fast
        kernel = s.compiled(None, sim.dt_star, sim.statics.S0)
        assert kernel[0].py_func.__module__.endswith("ader3_nb" if fast else "ader_nb")
        Ts, first, status, _, batch = advance(sim, kernel, sim.T0, sim.n_steps, 400)
        out.append((status, Ts, s.v.copy(), s.w.copy(), batch.cable_xyz, batch.scalars))
    (ra, *a), (rb, *b) = out
    assert ra == rb == 0
    for x, y in zip(a, b, strict=True):
        assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y))


def test_step_matches_general_step(monkeypatch):
    """One `Ader.step` with and without the tension law's predictor (tension_law False: constant T*)."""
    for law in (True, False):
        states = []
        for fast in (True, False):
            sim = _sim(monkeypatch, load_scenario("thesis-asym").with_overrides(scheme="ader3", cells_per_span=12),
                       "fast" if fast else "general")  # fmt: skip
            sim.scheme.tension_law = law
            for k in range(5):
                sim.scheme.step(sim.T0 + 0.3, k * sim.dt_star, sim.dt_star)
            states.append((sim.scheme.v.copy(), sim.scheme.w.copy()))
        for x, y in zip(*states, strict=True):
            assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y))
