"""Helpers of the fast-kernel tests: one run with the linear-map kernels ("fast"), the general compiled
ones ("general") or numpy, and the comparison of two runs (tension history, positions, state, stats)."""

import numpy as np

from solver import Simulation
from solver.schemes import ader, kernels


def make_sim(monkeypatch, sc, which: str) -> Simulation:
    """which: "fast" (the linear-map kernels: ader3_nb, ader_lin_nb), "general" (ader_nb) or "numpy"."""
    monkeypatch.setenv(kernels.ENV, "numpy" if which == "numpy" else "numba")
    monkeypatch.setenv(ader.FAST_ENV, "1" if which == "fast" else "0")
    sim = Simulation(sc)
    assert getattr(sim.scheme, "fast", False) == (which == "fast")
    return sim


def compare_runs(monkeypatch, sc, ref: str = "general", rtol: float = 1e-11) -> Simulation:
    runs = []
    for which in ("fast", ref):
        sim = make_sim(monkeypatch, sc, which)
        runs.append((sim, list(sim.frames())))
    (sa, fa), (sb, fb) = runs
    Ta, Tb = (np.array([f.tension_N for f in fr]) for fr in (fa, fb))
    assert Ta.size == Tb.size and sa.stats.steps == sb.stats.steps == sa.n_steps
    scale = np.max(np.abs(Ta))
    assert np.max(np.abs(Ta - Tb)) <= rtol * scale, np.max(np.abs(Ta - Tb)) / scale
    xa, xb = np.stack([f.cable_xyz for f in fa]), np.stack([f.cable_xyz for f in fb])
    assert np.max(np.abs(xa - xb)) <= rtol * 1e3 * np.max(np.abs(xa))
    for u, r in ((sa.scheme.v, sb.scheme.v), (sa.scheme.w, sb.scheme.w)):
        assert np.max(np.abs(u - r)) <= rtol * 1e2 * np.max(np.abs(r))
    a, b = sa.stats, sb.stats
    ref_T = max(abs(a.tension_max_star), 1.0)
    assert abs(a.tension_max_star - b.tension_max_star) <= rtol * ref_T
    assert abs(a.tension_min_star - b.tension_min_star) <= rtol * ref_T
    assert a.unloaded_events == b.unloaded_events
    assert len(a.slack_intervals_star) == len(b.slack_intervals_star)
    if a.slack_intervals_star:
        assert np.allclose(a.slack_intervals_star, b.slack_intervals_star, rtol=0, atol=2 * sa.dt_star)
    return sa
