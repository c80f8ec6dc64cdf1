"""The galloping sink's batch extremes (clamp tension, string swing; numpy over a batch) equal the same
formulas written out frame by frame, on solver runs with wind, slack and tension sections."""

import math

import numpy as np
import pytest

from gallop_viz.analysis.galloping import clamp_tensions, string_swings
from solver import load_scenario, simulate
from solver.run.batch import FrameBatch


def clamp_of_frame(cable, tension):
    """max over spans and their two end segments of T |segment| / |dx| (nan if a dx is 0)."""
    best = 0.0
    for n in range(cable.shape[0]):
        for a, b in ((0, 1), (-2, -1)):
            s = cable[n, b] - cable[n, a]
            if not abs(s[0]) > 0:
                return math.nan
            best = max(best, tension[n] * math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2) / abs(s[0]))
    return best


def swings_of_frame(pivots, ends):
    if not len(pivots):
        return [-1.0, -1.0, -1.0]
    out = [-1.0, -1.0, -1.0]
    for p, e in zip(pivots, ends, strict=True):
        rx, ry, rz = e - p
        down = max(-rz, 1e-12)
        angles = (math.atan2(math.hypot(rx, ry), down), math.atan2(abs(rx), down), math.atan2(abs(ry), down))
        out = [max(o, math.degrees(a)) for o, a in zip(out, angles, strict=True)]
    return out


@pytest.mark.parametrize(
    "sc",
    [
        load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=30.0, every_s=1.0),
        load_scenario("thesis-15m").with_overrides(t_end_s=3.0, every_steps=50),  # slack: strings unloaded
        load_scenario("line-sections").with_overrides(t_end_s=3.0, every_s=0.5),  # strain towers
    ],
    ids=["wind", "slack", "sections"],
)
def test_batch_extremes_equal_frame_by_frame(sc):
    sim = simulate(sc)
    info = sim.info()
    frames = list(sim.frames())
    b = FrameBatch.of_frames(frames)
    counts = [s.n_spans for s in info.sections] or [info.n_spans]
    per = b.section_tension_N if b.section_tension_N is not None else b.tension_N[:, None]
    T = np.repeat(per, counts, axis=1)
    want = [clamp_of_frame(f.cable_xyz, T[j]) for j, f in enumerate(frames)]
    np.testing.assert_allclose(clamp_tensions(b.cable_xyz, T), want, rtol=1e-14)
    want = [swings_of_frame(f.string_pivot_xyz, f.string_end_xyz) for f in frames]
    np.testing.assert_allclose(string_swings(b.string_pivot_xyz, b.string_end_xyz), want, rtol=1e-14)
    assert len(frames) > 3


def test_clamp_tension_uses_each_sections_tension():
    cable = np.zeros((1, 2, 3, 3))
    cable[0, :, :, 0] = [[0, 1, 2], [2, 3, 4]]
    cable[0, 0, 1, 2] = 1.0  # span 1's end segments rise 1 m per metre: stretch sqrt(2)
    assert clamp_tensions(cable, np.array([[10.0, 100.0]]))[0] == pytest.approx(100.0)  # span 2: straight, 100 N
    assert clamp_tensions(cable, np.array([[100.0, 10.0]]))[0] == pytest.approx(100.0 * np.sqrt(2.0))
    cable[0, 1, 1, 0] = 2.0  # span 2's first segment has no length along the line
    assert math.isnan(clamp_tensions(cable, np.array([[100.0, 10.0]]))[0])
    assert string_swings(np.zeros((1, 0, 3)), np.zeros((1, 0, 3))).tolist() == [[-1.0, -1.0, -1.0]]
