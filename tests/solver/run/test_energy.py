"""Energy (MODEL.md section 3): the invariant's drift measures the scheme's dissipation."""

import pytest

from tests.conftest import run_frames, series


def _drift(**overrides):
    sim, frames = run_frames("thesis-8m", **overrides)
    E = series(frames, "energy_star")
    return (E[-1] - E[0]) / abs(E[0]), sim


def test_thesis_numerics_drift_and_finer_grid_drifts_less():
    coarse, sim = _drift()
    assert sim.dt_star == pytest.approx(1e-3) and sim.scheme.cells == 100
    # upwind dissipates: energy falls, by about 4.7 % of |E0| at the thesis numerics
    assert -0.06 < coarse < -0.035
    fine, _ = _drift(cells_per_span=200, dt_star=5e-4)
    finer, _ = _drift(cells_per_span=400, dt_star=2.5e-4)
    assert coarse < fine < finer < 0
    # The released shape is not smooth (a kink runs in from each support), so the dissipation of a
    # first-order scheme falls slowly with refinement (measured 4.68 %, 4.29 %, 3.53 %, 2.63 % of
    # |E0| for 100 ... 800 cells at CFL 0.14); require a clear decrease over two halvings.
    assert abs(finer) < 0.85 * abs(coarse)


def test_energy_in_joules_uses_the_scale():
    sim, frames = run_frames("thesis-8m", t_end_star=0.1)
    f = frames[0]
    assert f.energy_J == pytest.approx(f.energy_star * sim.statics.energy_scale_J, rel=1e-14)
