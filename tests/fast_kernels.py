"""Helpers of the fast-kernel tests: one run with the linear-map kernels ("fast"), the general compiled
ones ("general") or numpy, and the comparison of two runs (tension history, positions, state, stats)."""

import numpy as np

from solver import Simulation
from solver.schemes import kernels


def make_sim(monkeypatch, sc, which: str) -> Simulation:
    """which: "fast" (the linear-map kernels: ader3_nb, ader_lin_nb, ader3_source_nb), "general" (ader_nb,
    ader_source_nb: `Ader.fast` set False) or "numpy"."""
    monkeypatch.setenv(kernels.ENV, "numpy" if which == "numpy" else "numba")
    sim = Simulation(sc)
    if which == "general":
        sim.scheme.fast = False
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


def close(a, b, rtol: float = 1e-11) -> None:
    """max |a - b| <= rtol max |b| (arrays of one shape)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    err = np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300)
    assert err <= rtol, err


def assert_forced_runs_agree(a, fa, b, fb, rtol: float) -> None:
    """Two forced (wind) runs a, b with their frames fa, fb: the same frames, tension, energy, work, loss,
    positions, state, accumulators and step statistics to rtol."""
    assert len(fa) == len(fb) > 2
    assert [f.step for f in fa] == [f.step for f in fb]
    for key in ("tension_star", "energy_star", "work_in_J", "damping_loss_J"):
        close([getattr(f, key) for f in fa], [getattr(f, key) for f in fb], rtol)
    close([f.cable_xyz for f in fa], [f.cable_xyz for f in fb], rtol)
    for x, y in ((a.scheme.v, b.scheme.v), (a.scheme.w, b.scheme.w)):
        close(x, y, rtol)
    close([a.work_star, a.loss_star], [b.work_star, b.loss_star], rtol)
    close([a.stats.tension_min_star, a.stats.tension_max_star], [b.stats.tension_min_star, b.stats.tension_max_star])
    assert a.stats.steps == b.stats.steps == a.n_steps
    assert a.stats.unloaded_events == b.stats.unloaded_events
    assert a.stats.slack_intervals_star == b.stats.slack_intervals_star


def advance(sim, kernel, T: float, n0: int, n: int, limit: float | None = None):
    """n steps of a compiled kernel (`CableScheme.compiled`) from step n0 through the run driver
    (`compiled_loop.run`, one frame at the end): (T* after each step done, first step index of each
    unloaded support or -1, status, [work, loss], the frame's batch)."""
    from solver.run import compiled_loop
    from solver.run.batch import FrameBatch

    N = sim.scenario.line.n_spans
    batch = FrameBatch.empty(1, N, sim.s.size, N - 1, sim.geometry.tower_top[1:-1])
    Ts, first, acc = np.empty(n), np.full(max(N - 1, 0), -1, dtype=np.int64), np.zeros(2)
    out = (batch.cable_xyz, batch.string_end_xyz, batch.string_swing_deg, batch.support_pull_N, batch.tower_load_N,
           batch.scalars)  # fmt: skip
    limit = sim.scheme.cfl_limit if limit is None else limit
    args = (np.array([n]), sim.dt_star, sim.scheme.ds_min, limit, False, N, *sim._frame_constants())
    _, status, done, _ = compiled_loop.run_kernel(kernel, T, n0, *args, out, Ts, first, acc)
    sim.scheme.after_run((n0 + done) * sim.dt_star)
    return Ts[:done], first, status, acc, batch
