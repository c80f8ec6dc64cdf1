"""The compiled run driver of forced runs (`compiled_loop.run` with the steps of
`solver/schemes/ader_source_nb.py`, `ader3_source_nb.py`, `upwind_nb.py`) against the per-step loop of
`Simulation.frames` (ADER `step_forced`
with the numpy source predictor; Strang splitting with `Forcing.kick` and the scheme's step).

gallop-thesis-10ms shortened (2 N rows, one boundary rate per row, wind and damping): the tension at
every step, the state, the work and damping-loss accumulators, the frames and the run statistics agree
to round-off (only the order of some sums differs; Strang splitting runs the same arithmetic).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.run import compiled_loop
from solver.schemes import ader, kernels
from tests.fast_kernels import assert_forced_runs_agree

pytest.importorskip("numba")

#: Relative agreement (the predictor's sums run in another order than numpy's einsum).
RTOL = 1e-11


def _run(monkeypatch, sc, compiled: bool, method: str | None = None):
    monkeypatch.setenv(kernels.ENV, "numba")
    sim = Simulation(sc)
    if method is not None:
        sim.scheme.source_method = method
    assert compiled_loop.kernel(sim) is not None
    with monkeypatch.context() as m:
        if not compiled:
            m.setattr(compiled_loop, "kernel", lambda s: None)
        frames = list(sim.frames())
    return sim, frames


def _compare(monkeypatch, sc, method: str | None = None, rtol: float = RTOL) -> Simulation:
    (a, fa), (b, fb) = (_run(monkeypatch, sc, c, method) for c in (True, False))
    assert_forced_runs_agree(a, fa, b, fb, rtol)
    assert abs(a.scheme.t_star - b.scheme.t_star) <= 1e-12 if hasattr(a.scheme, "t_star") else True
    return a


def _wind(**kw):
    return load_scenario("gallop-thesis-10ms").with_overrides(**({"t_end_s": 4.0, "every_steps": 1} | kw))


@pytest.mark.parametrize("scheme", ["ader3", "ader2", "ader3-eno"])
def test_predictor_matches_step_forced(monkeypatch, scheme):
    """Sources in the predictor: the tension after every step (a frame at every step), states, work, loss."""
    sim = _compare(monkeypatch, _wind(scheme=scheme, cells_per_span=20))
    assert sim.work_star > 0.0 and sim.loss_star > 0.0


@pytest.mark.parametrize("scheme", ["ader3", "upwind"])
def test_strang_matches_kick_step_kick(monkeypatch, scheme):
    """Strang splitting (upwind's method, ADER's on request): the same arithmetic as the per-step loop
    (with upwind to 1e-12: the same expressions, but the tension integral's four running sums compile
    differently inside the fused loop, 1.7e-13 seen; the per-step ader3 may run the fast linear kernel)."""
    sc = _wind(scheme=scheme, cells_per_span=20, every_steps=7)
    if scheme == "upwind":
        sc = sc.with_overrides(cfl=0.9)
    sim = _compare(monkeypatch, sc, method="strang", rtol=1e-12 if scheme == "upwind" else RTOL)
    assert sim.scheme.source_method == "strang"


def test_longer_run_and_frame_cadence(monkeypatch):
    """The scenario's own numerics (ader3, 40 cells) over 12 s with its frame cadence (several steps a frame)."""
    sc = load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=12.0)
    sim = _compare(monkeypatch, sc, rtol=1e-10)
    assert sim.every_steps > 1


def test_unequal_spans(monkeypatch):
    """Three spans of different lengths in the wind: one cell size per row, Lambda the sum of the lengths."""
    sc = load_scenario("gallop-thesis-10ms")
    line = dataclasses.replace(sc.line, spans_m=(300.0, 340.0, 280.0))
    sc = dataclasses.replace(sc, line=line, initial=(sc.initial[0],) * 3)
    sc = sc.with_overrides(cells_per_span=16, t_end_s=3.0, every_steps=5)
    sim = _compare(monkeypatch, sc)
    assert np.ptp(sim.scheme.ds_rows) > 0.0 and sim.scheme.tension_spans != 3


def test_unstable_step_is_cut_as_in_per_step_loop(monkeypatch):
    """A time step above the stability limit is cut (`solver.run.step_choice`), by the compiled loop and the
    per-step loop alike: the same step changes, frames at the times of the uncut schedule, the same tensions."""
    out = []
    for compiled in (True, False):
        monkeypatch.setenv(kernels.ENV, "numba")
        sim = Simulation(_wind(cells_per_span=20, every_steps=3))
        sim.dt_star *= 2.5
        dt0 = sim.dt_star
        with monkeypatch.context() as m:
            if not compiled:
                m.setattr(compiled_loop, "kernel", lambda s: None)
            frames = list(sim.frames())
        assert sim.stats.step_changes and sim.stats.t_star == pytest.approx(sim.n_steps * sim.dt_star)
        assert np.allclose([f.t_star for f in frames[:-1]], 3 * dt0 * np.arange(len(frames) - 1), rtol=1e-12)
        out.append(([(f.t_star, f.tension_star) for f in frames], sim.stats.step_changes, sim.stats.steps))
    assert out[0][1:] == out[1][1:]
    np.testing.assert_allclose(np.array(out[0][0]), np.array(out[1][0]), rtol=1e-9, atol=1e-12)


class _OwnStep(ader.registered()[3]):
    """ader3 with its own `step_forced` (a subclass that changes it steps one by one)."""

    def step_forced(self, T, t_star, dt_star, forcing):
        return super().step_forced(T, t_star, dt_star, forcing)


def test_applies(monkeypatch):
    """The compiled loop runs only what it replaces: numba kernels, the scheme's own methods, a method it has."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sc = _wind(cells_per_span=20)
    assert compiled_loop.kernel(Simulation(sc)) is not None
    monkeypatch.setattr("solver.schemes.get", lambda name: _OwnStep)
    sim = Simulation(sc)
    assert compiled_loop.kernel(sim) is None
    sim.scheme.source_method = "strang"  # Strang does not use step_forced
    assert compiled_loop.kernel(sim) is not None
    monkeypatch.undo()
    monkeypatch.setenv(kernels.ENV, "numba")
    up = Simulation(sc.with_overrides(scheme="upwind", cfl=0.9))
    assert compiled_loop.kernel(up) is not None
    up.scheme.source_method = "predictor"  # upwind has no source-coupled step
    assert compiled_loop.kernel(up) is None
    monkeypatch.setenv(kernels.ENV, "numpy")
    assert compiled_loop.kernel(Simulation(sc)) is None
