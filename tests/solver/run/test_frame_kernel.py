"""The compiled frame builder (`solver.run.frame_nb`) gives the numpy frame to round-off."""

import numpy as np
import pytest

from solver import load_scenario, simulate

FIELDS = ("cable_xyz", "string_end_xyz", "string_swing_deg", "support_pull_N", "energy_J", "y_drift_star", "work_in_J")


def _worst(sc) -> dict[str, float]:
    sim = simulate(sc)
    assert sim.scheme.kernels == "numba"
    worst: dict[str, float] = {}
    n = 0
    for f in (b.frame(0) for b in sim.batches(1)):
        sim.scheme.kernels = "numpy"  # the numpy frame of the same state
        ref = sim.frame(f.step, f.t_star, f.tension_star)
        sim.scheme.kernels = "numba"
        for name in FIELDS:
            a, b = np.asarray(getattr(f, name)), np.asarray(getattr(ref, name))
            if b.size:
                worst[name] = max(worst.get(name, 0.0), float(np.max(np.abs(a - b)) / (1e-300 + np.max(np.abs(b)))))
        n += 1
    assert n > 5
    return worst


@pytest.mark.parametrize(
    "sc",
    [
        load_scenario("thesis-15m").with_overrides(t_end_s=4.0, every_steps=97),  # slack, unloaded string
        load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=12.0, every_s=1.0),  # 3-D, wind, damping
        load_scenario("line-sections").section_scenario(1).with_overrides(t_end_s=3.0, every_s=0.5),  # unequal
    ],
    ids=["slack", "wind", "unequal-spans"],
)
def test_compiled_frame_equals_numpy_frame(monkeypatch, sc):
    # the numpy frame is built from the solver's state at the frame: batches of one frame, so the state
    # does not run ahead (batches of more frames are the same frames, tests/solver/run/test_frame_blocks.py)
    worst = _worst(sc)
    assert max(worst.values()) < 1e-13, worst
    assert worst["cable_xyz"] == 0.0  # the same operations in the same order
