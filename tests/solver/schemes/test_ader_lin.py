"""The general-m linear-map ADER kernels (`solver/schemes/ader_lin_nb.py`: ader2, ader2-r0, ader4, ader4-r2,
ader5) against the general numba kernels (`ader_nb`, `Ader.fast` False) and the numpy reference: same runs
to round-off.

Full thesis runs through the compiled run driver (`compiled_loop.run`): tension at every frame, cable positions,
tension extremes, slack intervals and unloaded supports; slack phases (thesis-15m, thesis-6m); unequal spans
(a section of line-sections without its wind: a cell size per row); the 3-D layout (2 N rows, each with its
boundary rate, Lambda = N) with wind by Strang splitting through `Ader.step`; the kernels called directly on
a 3-D state; single steps with and without the tension law; m = 3 against the hand-written `ader3_nb`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.schemes import ader, kernels
from solver.schemes.reconstruct import stencil_matrices
from tests.fast_kernels import advance, compare_runs, make_sim

#: kernel comparisons on slack starts, for every scheme (`gallop run` refuses some there)
pytestmark = pytest.mark.usefixtures("allow_slack_starts")

pytest.importorskip("numba")

#: Relative agreement of tension histories and states (only the order of sums differs).
RTOL = 1e-11
#: The fixed-stencil schemes of `ader_lin_nb` (ader3 runs `ader3_nb`).
SCHEMES = ["ader2", "ader2-r0", "ader4", "ader4-r2", "ader5"]
CLASSES = {cls.name: cls for cls in ader.registered()}


def _sim(monkeypatch, sc, which: str) -> Simulation:
    return make_sim(monkeypatch, sc, which)


def _compare(monkeypatch, sc, ref: str = "general", rtol: float = RTOL) -> Simulation:
    return compare_runs(monkeypatch, sc, ref, rtol)


def test_selection(monkeypatch):
    """Every fixed stencil is fast with numba kernels and runs its linear-map kernel in the driver; ENO runs
    the general one; numpy kernels have no compiled run."""
    monkeypatch.setenv(kernels.ENV, "numba")
    for name, cls in CLASSES.items():
        s = cls(2, 12, 0.1)
        s.init_state(np.zeros((2, 13)), np.zeros((2, 13)))
        assert s.fast == (cls.shift is not None), name
        module = s.compiled(None, 0.01, -1.0)[0].py_func.__module__
        want = "ader_nb" if cls.shift is None else ("ader3_nb" if name == "ader3" else "ader_lin_nb")
        assert module.endswith(want), (name, module)
    monkeypatch.setenv(kernels.ENV, "numpy")
    assert not any(cls(2, 12, 0.1).fast for cls in CLASSES.values())
    assert all(cls(2, 12, 0.1).compiled(None, 0.01, -1.0) is None for cls in CLASSES.values())


@pytest.mark.parametrize("scheme", SCHEMES)
def test_full_thesis_8m_run_against_general_kernels(monkeypatch, scheme):
    sc = load_scenario("thesis-8m").with_overrides(scheme=scheme, cells_per_span=40, every_steps=10)
    sim = _compare(monkeypatch, sc)
    assert sim.scheme.t_star == sim.n_steps * sim.dt_star  # the driver leaves the scheme's clock at the end


@pytest.mark.parametrize("scheme", ["ader2-r0", "ader5"])
def test_thesis_8m_against_numpy(monkeypatch, scheme):
    sc = load_scenario("thesis-8m").with_overrides(scheme=scheme, cells_per_span=12, t_end_s=3.0, every_steps=20)
    _compare(monkeypatch, sc, ref="numpy")


@pytest.mark.parametrize("case", ["thesis-15m", "thesis-6m"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_slack_cases(monkeypatch, case, scheme):
    """thesis-15m goes slack and unloads a support; thesis-6m starts slack (T* <= 0: c = 0, no T^(k))."""
    sc = load_scenario(case).with_overrides(scheme=scheme, cells_per_span=30, every_steps=25)
    sim = _compare(monkeypatch, sc)
    assert sim.stats.slack_intervals_star
    if case == "thesis-15m":
        assert sim.stats.unloaded_events


@pytest.mark.parametrize("scheme", SCHEMES)
def test_unequal_spans(monkeypatch, scheme):
    """A tension section of line-sections (spans 300, 340, 280 m) without wind and damping: one cell size
    per row (three distinct ones), Lambda the sum of the lengths."""
    sc = dataclasses.replace(load_scenario("line-sections").section_scenario(0), wind=None, damping=None)
    sc = sc.with_overrides(scheme=scheme, cells_per_span=20, t_end_s=10.0, every_steps=20)
    sim = _compare(monkeypatch, sc)
    ds = sim.scheme.ds_rows
    assert np.unique(ds).size == 3 and sim.scheme.tension_spans != 3


def _per_step(scheme: str) -> type[ader.Ader]:
    """The scheme stepped one by one through `step` (a subclass that changes `step`: no compiled run loop)."""

    def step(self, T, t_star, dt_star):
        ader.Ader.step(self, T, t_star, dt_star)

    return type("PerStep", (CLASSES[scheme],), {"step": step, "source_method": "strang"})


@pytest.mark.parametrize("scheme", SCHEMES)
def test_3d_wind_strang_through_step(monkeypatch, scheme):
    """gallop-thesis-10ms shortened: 2 N rows with their own boundary rates, wind and damping by Strang
    splitting around `Ader.step` (the per-step loop of `Simulation.frames`)."""
    cls = _per_step(scheme)
    monkeypatch.setattr("solver.schemes.get", lambda name: cls)
    sc = load_scenario("gallop-thesis-10ms").with_overrides(cells_per_span=12, t_end_s=3.0)
    sim = _compare(monkeypatch, sc)
    assert sim.scheme.name == scheme and sim.scheme.v.shape[0] == 2 * sim.scenario.line.n_spans
    assert np.ptp(sim.scheme._rates()) > 0.0


@pytest.mark.parametrize("scheme", SCHEMES)
def test_kernels_on_a_3d_state(monkeypatch, scheme):
    """`ader_lin_nb.run_step` against `ader_nb.run_step` through the run driver from a 3-D state (2 N rows,
    one boundary rate per row, Lambda = N) after some wind, without the sources: tensions, states, frame."""
    sc = load_scenario("gallop-thesis-10ms").with_overrides(scheme=scheme, cells_per_span=16, t_end_s=2.0)
    sim = _sim(monkeypatch, sc, "fast")
    list(sim.frames())
    s = sim.scheme
    v0, w0 = s.v.copy(), s.w.copy()
    out = []
    for fast in (True, False):
        s.v[:], s.w[:], s.fast = v0, w0, fast
        Ts, first, status, _, batch = advance(sim, s.compiled(None, sim.dt_star, sim.statics.S0), sim.T0, sim.n_steps,
                                              300)  # fmt: skip
        out.append((status, Ts, s.v.copy(), s.w.copy(), batch.cable_xyz, batch.scalars))
    (ra, *a), (rb, *b) = out
    assert ra == rb == 0
    for x, y in zip(a, b, strict=True):
        assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_step_matches_general_step(monkeypatch, scheme):
    """`Ader.step` with and without the tension law's predictor (tension_law False: constant T*), on the
    fewest cells a scenario allows and on more."""
    for cells in (max(CLASSES[scheme].order, 4), 12):
        for law in (True, False):
            states = []
            for which in ("fast", "general"):
                sc = load_scenario("thesis-asym").with_overrides(scheme=scheme, cells_per_span=cells)
                sim = _sim(monkeypatch, sc, which)
                sim.scheme.tension_law = law
                for k in range(5):
                    sim.scheme.step(sim.T0 + 0.3, k * sim.dt_star, sim.dt_star)
                states.append((sim.scheme.v.copy(), sim.scheme.w.copy()))
            for x, y in zip(*states, strict=True):
                assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y))


def test_m3_against_ader3_nb(monkeypatch):
    """The general-m kernel for m = 3, r = 1 against the hand-specialised `ader3_nb` (same map), both
    through the run driver."""
    from solver.schemes import ader_lin_nb

    sim = _sim(monkeypatch, load_scenario("thesis-8m").with_overrides(scheme="ader3", cells_per_span=30), "fast")
    s = sim.scheme
    v0, w0 = s.v.copy(), s.w.copy()
    dt, S0 = sim.dt_star, sim.statics.S0
    out = []
    for lin in (True, False):
        s.v[:], s.w[:] = v0, w0
        kernel = s.compiled(None, dt, S0)
        if lin:
            state, (du, di) = ader_lin_nb.run_state(s.v, s.w, s.ds_rows, 3, 1)
            _, nodes, _, prm = kernel  # ader3_nb's: the common ADER prm first
            kernel = (ader_lin_nb.run_step, nodes, state, prm + (ader_lin_nb.tables(3, 1), 1, du, di))
        Ts, _, status, _, batch = advance(sim, kernel, sim.T0, 0, 500)
        out.append((status, Ts, s.v.copy(), s.w.copy(), batch.cable_xyz))
    (ra, *a), (rb, *b) = out
    assert ra == rb == 0
    for x, y in zip(a, b, strict=True):
        assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y))


@pytest.mark.parametrize("scheme", [*SCHEMES, "ader3"])
def test_step_kernel_on_random_states(scheme):
    """One step of `ader_lin_nb` against `ader_nb` on random states: every row its own cell size and
    boundary rate, with and without the tension law; from the fewest cells the stencil allows (n = m: no
    interior face, every face next to a span end) up."""
    from solver.schemes import ader_lin_nb, ader_nb

    rng = np.random.default_rng(7)
    cls = CLASSES[scheme]
    m, r = cls.order, cls.shift
    C = stencil_matrices(m)
    for rows, n in ((4, m), (3, m + 2), (2, 40)):
        s = cls(rows, n, 0.1)
        v0, w0 = rng.standard_normal((rows, n)), 2.0 + rng.standard_normal((rows, n))
        ds = (1.0 + 0.1 * np.arange(rows)) / n
        rate, dt = rng.standard_normal(rows), 0.5 / n
        for law in (True, False):
            v1, w1, v2, w2 = v0.copy(), w0.copy(), v0.copy(), w0.copy()
            ader_lin_nb.step(v1, w1, 1.3, 0.2, dt, ds, rate, law, 2.5, s._tabs(dt), m, r)
            starts = s._starts.astype(np.int64)
            cv, cw = (ader_nb.coefficients(u, starts, False, C, np.empty((rows, n, m))) for u in (v2, w2))
            ader_nb.step(v2, w2, cv, cw, 1.3, 0.2, dt, ds, rate, law, 2.5, s._tabs(dt))
            for x, y in ((v1, v2), (w1, w2)):
                assert np.max(np.abs(x - y)) <= 1e-13 * np.max(np.abs(y))


def test_generated_loops_up_to_date():
    """The unrolled interior loops in ader_lin_loops_nb.py are the text `generated_block` produces (regenerate
    with `python -m solver.schemes.ader_lin_loops_nb` after changing `tables` or `_source`)."""
    from pathlib import Path

    from solver.schemes import ader_lin_loops_nb

    assert ader_lin_loops_nb.generated_block() in Path(ader_lin_loops_nb.__file__).read_text()
