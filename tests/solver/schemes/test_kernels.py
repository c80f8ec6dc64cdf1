"""Compiled (numba) kernels against the numpy reference: same runs to round-off, for every scheme.

Each run is made twice in the same process, GALLOP_KERNELS=numpy and =numba, and compared: the
tension at every frame, the cable positions, and the per-step statistics (tension extremes, slack
intervals, unloaded supports) that the compiled run loop (`solver.run.compiled_loop`) rebuilds from its
tension history. The numba side also exercises the on-disk cache (the kernels are compiled once per
machine; `test_kernels_cache.py` checks that a fresh process loads them).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import Simulation, load_scenario, schemes
from solver.errors import InputError
from solver.schemes import kernels

#: kernel comparisons on slack starts, for every scheme (`gallop run` refuses some there)
pytestmark = pytest.mark.usefixtures("allow_slack_starts")

pytest.importorskip("numba")

#: Relative agreement of the tension histories (numpy's pairwise sums against sequential ones).
RTOL = 1e-12
#: ENO picks each stencil by comparing two differences; where they tie to round-off either choice is
#: right, and the choice is not a continuous function of the data: the numpy run alone, with its initial
#: w scaled by 1 + 1e-15, moves nodes of thesis-asym (ader3-eno) by 1.4 cm after 9 s, as numba does.
#: The tension history stays within 1e-12 in 2-D and 1e-8 with wind; positions are held to 5 cm.
RTOL_ENO_WIND = 1e-8
#: ader5 on thesis-asym: the run's own round-off amplification (see the test).
RTOL_ADER5_ASYM = 5e-12
ENO_POSITIONS_M = 0.05


def _run(monkeypatch, which: str, name, **overrides):
    monkeypatch.setenv(kernels.ENV, which)
    sc = load_scenario(name) if isinstance(name, str) else name
    sim = Simulation(sc.with_overrides(**overrides))
    assert sim.scheme.kernels == which
    frames = list(sim.frames())
    return sim, frames


def _compare(monkeypatch, name, rtol: float, **overrides):
    (sa, fa), (sb, fb) = (_run(monkeypatch, k, name, **overrides) for k in ("numpy", "numba"))
    Ta, Tb = (np.array([f.tension_N for f in fr]) for fr in (fa, fb))
    assert Ta.size == Tb.size and sa.stats.steps == sb.stats.steps == sa.n_steps
    scale = np.max(np.abs(Ta))
    assert np.max(np.abs(Ta - Tb)) <= rtol * scale, np.max(np.abs(Ta - Tb)) / scale
    xa, xb = np.stack([f.cable_xyz for f in fa]), np.stack([f.cable_xyz for f in fb])
    eno = overrides["scheme"].endswith("eno")
    assert np.max(np.abs(xa - xb)) <= (ENO_POSITIONS_M if eno else rtol * 1e3 * np.max(np.abs(xa)))
    a, b = sa.stats, sb.stats
    ref = max(abs(a.tension_max_star), 1.0)
    assert abs(a.tension_max_star - b.tension_max_star) <= rtol * ref
    assert abs(a.tension_min_star - b.tension_min_star) <= rtol * ref
    assert a.unloaded_events == b.unloaded_events
    assert len(a.slack_intervals_star) == len(b.slack_intervals_star)
    if a.slack_intervals_star:
        assert np.allclose(a.slack_intervals_star, b.slack_intervals_star, rtol=0, atol=2 * sa.dt_star)
    return a


def test_upwind_full_thesis_run_with_thesis_numerics(monkeypatch):
    """thesis-15m, 10,000 steps: slack intervals and an unloaded support on the way."""
    stats = _compare(monkeypatch, "thesis-15m", RTOL, scheme="upwind", cells_per_span=100, dt_star=1e-3,
                     t_end_star=10.0, every_steps=10)  # fmt: skip
    assert stats.slack_intervals_star and stats.unloaded_events  # the case exercises both


@pytest.mark.parametrize("scheme", [n for n in schemes.names() if n != "upwind"])
def test_every_other_scheme_over_a_full_thesis_run(monkeypatch, scheme):
    """thesis-asym to its end time (ADER at its default Courant number, modal with RK4), 2 spans.
    ader5 on this case amplifies round-off ~1000x over the run (a 1e-15 change of the initial w moves its
    tension history by 1.3e-12-2.6e-12 with either kernel), hence its own tolerance."""
    rtol = RTOL_ADER5_ASYM if scheme == "ader5" else RTOL
    stats = _compare(monkeypatch, "thesis-asym", rtol, scheme=scheme, cells_per_span=40, every_steps=50)
    assert stats.slack_intervals_star  # the case goes slack: the compiled loop's statistics are checked


@pytest.mark.parametrize("scheme", [n for n in schemes.names() if schemes.get(n).supports_forcing])
def test_every_forced_scheme_with_wind(monkeypatch, scheme):
    """3-D rows (vertical and across), one boundary rate per row, wind and damping sources."""
    rtol = RTOL_ENO_WIND if scheme.endswith("eno") else RTOL
    _compare(monkeypatch, "gallop-thesis-10ms", rtol, scheme=scheme, cells_per_span=20, t_end_s=20.0)


@pytest.mark.parametrize("scheme", ["upwind", "ader3"])
@pytest.mark.parametrize("variant", ["polynomial aero set", "damping only"])
def test_forced_variants(monkeypatch, scheme, variant):
    """The compiled source step with the other kind of aero set (a polynomial) and without wind."""
    sc = load_scenario("gallop-thesis-subcritical")
    if variant == "damping only":
        sc = dataclasses.replace(sc, wind=None)
    else:
        sc = dataclasses.replace(sc, wind=dataclasses.replace(sc.wind, aero="den-hartog-cubic"))
    _compare(monkeypatch, sc, RTOL, scheme=scheme, cells_per_span=20, t_end_s=20.0)


@pytest.mark.parametrize("scheme", schemes.names())
def test_one_step_agrees_on_a_rough_state(monkeypatch, scheme):
    """A single step from a random state with per-row boundary rates (ADER: also without the tension
    law, as the linear tests use it): the kernels, not only whole runs, agree to round-off."""
    rng = np.random.default_rng(7)
    cells, rows = 24, 3
    Y0 = np.zeros((rows, cells + 1))
    Y0[:, 1:-1] = rng.normal(size=(rows, cells - 1)) * 0.05 - 0.5
    v0 = rng.normal(size=(rows, cells + 1)) * 0.1
    out = {}
    for which in ("numpy", "numba"):
        monkeypatch.setenv(kernels.ENV, which)
        sch = schemes.get(scheme)(rows, cells, 0.3)
        if sch.supports_forcing:
            sch.vb_rate = np.array([2.4, -0.3, 1.1])
        if hasattr(sch, "tension_law"):
            sch.tension_law = scheme != "ader3"  # one case with a given constant T*
        sch.init_state(Y0, v0)
        T = 0.3 + float(np.sum(sch.w2_per_span())) / (2.0 * rows)
        w2_before = sch.w2_per_span()
        for n in range(3):
            sch.step(T, n * 0.004, 0.004)
        out[which] = (w2_before, *sch.nodes(), *sch.end_slopes())
    for a, b in zip(out["numpy"], out["numba"], strict=True):
        assert np.max(np.abs(a - b)) <= 1e-13 * max(1.0, np.max(np.abs(a)))


@pytest.mark.parametrize("scheme", ["upwind", "ader3", "ader3-eno", "ader2", "modal"])
def test_compiled_loop_stops_on_instability_and_nan(monkeypatch, scheme):
    """The run driver stops before a step above the stability limit and after a step that made T* non-finite,
    for every kind of compiled step."""
    from tests.fast_kernels import advance

    monkeypatch.setenv(kernels.ENV, "numba")
    sim = Simulation(load_scenario("thesis-8m").with_overrides(scheme=scheme, cells_per_span=20))
    sch, dt, S0 = sim.scheme, sim.dt_star, sim.statics.S0
    Ts, first, status, _, _ = advance(sim, sch.compiled(None, dt, S0), sim.T0, 0, 5, limit=1e-6)
    assert status == 1 and Ts.size == 0 and first.tolist() == [-1]
    Ts, _, status, _, _ = advance(sim, sch.compiled(None, dt, S0), sim.T0, 0, 4)
    assert status == 0 and Ts.size == 4 and np.all(np.isfinite(Ts))
    state = sch.z if scheme == "modal" else sch.w
    state[0, 3] = np.nan
    Ts, _, status, _, _ = advance(sim, sch.compiled(None, dt, S0), float(Ts[-1]), 4, 6)
    assert status == 2 and Ts.size == 1 and np.isnan(Ts[-1])


def test_bad_kernel_choice_is_an_input_error(monkeypatch):
    monkeypatch.setenv(kernels.ENV, "fortran")
    with pytest.raises(InputError, match="GALLOP_KERNELS must be one of numpy, numba"):
        Simulation(load_scenario("thesis-8m"))
    monkeypatch.setenv(kernels.ENV, "")
    assert kernels.choice() == "numba"
