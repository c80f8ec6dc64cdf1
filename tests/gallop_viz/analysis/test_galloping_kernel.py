"""The compiled per-frame extremes of the galloping measures equal their numpy reference."""

import numpy as np
import pytest

from gallop_viz.analysis.galloping_nb import frame_extremes, frame_extremes_numpy
from solver import Simulation, load_scenario


@pytest.mark.parametrize(
    "sc",
    [
        load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=30.0, every_s=1.0),
        load_scenario("thesis-15m").with_overrides(t_end_s=3.0, every_steps=50),  # slack: strings unloaded
        load_scenario("line-sections").with_overrides(t_end_s=3.0, every_s=0.5),  # strain towers
    ],
    ids=["wind", "slack", "sections"],
)
def test_frame_extremes_equal_numpy(sc):
    sim = Simulation(sc)
    info = sim.info()
    n = 0
    for f in sim.frames():
        counts = [s.n_spans for s in info.sections] or [f.cable_xyz.shape[0]]
        per = f.section_tension_N if f.section_tension_N is not None else [f.tension_N]
        T = np.repeat(np.asarray(per, dtype=float), counts)
        got = frame_extremes(f.cable_xyz, f.string_pivot_xyz, f.string_end_xyz, T)
        want = frame_extremes_numpy(f.cable_xyz, f.string_pivot_xyz, f.string_end_xyz, T)
        np.testing.assert_allclose(got, want, rtol=1e-14)
        n += 1
    assert n > 3


def test_clamp_tension_uses_each_sections_tension():
    cable = np.zeros((2, 3, 3))
    cable[:, :, 0] = [[0, 1, 2], [2, 3, 4]]
    cable[0, 1, 2] = 1.0  # span 1's end segments rise 1 m per metre: stretch sqrt(2)
    got = frame_extremes(cable, np.zeros((0, 3)), np.zeros((0, 3)), np.array([10.0, 100.0]))
    assert got[0] == pytest.approx(100.0)  # span 2 is straight but carries 100 N
    got = frame_extremes(cable, np.zeros((0, 3)), np.zeros((0, 3)), np.array([100.0, 10.0]))
    assert got[0] == pytest.approx(100.0 * np.sqrt(2.0))
    assert got[1:] == (-1.0, -1.0, -1.0)
