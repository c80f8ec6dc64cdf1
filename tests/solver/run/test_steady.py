"""The steady state stays steady to round-off over the whole thesis run (t* = 10)."""

import numpy as np

from tests.conftest import run_frames, series


def test_thesis_steady_stays_steady():
    sim, frames = run_frames("thesis-steady")
    T = series(frames, "tension_N")
    assert frames[-1].t_star >= 10.0 - 1e-12
    assert np.max(np.abs(T - T[0])) / T[0] < 1e-9
    assert T[0] == sim.statics.static_tension_N or abs(T[0] / sim.statics.static_tension_N - 1) < 1e-12
    xyz0 = frames[0].cable_xyz
    for f in frames:
        assert np.max(np.abs(f.cable_xyz - xyz0)) < 1e-9
    # the static shape is the parabola with its lowest point D below the supports
    assert np.min(xyz0[..., 2]) == np.float64(-9.0) or abs(np.min(xyz0[..., 2]) + 9.0) < 1e-12
    E = series(frames, "energy_J")
    assert np.max(np.abs(E - E[0])) < 1e-9 * abs(E[0])
    assert not any(f.slack for f in frames)
