"""The twist in the Viser sink (issue 21): at the first frame with the twist, a marker at mid-span of span 1 turned
by twist_mid_deg (a client receives it at the frame's coordinates), the readouts of the frame drawn, a plot of every
frame's twist; the marker follows the drawing's exaggeration with its angle true; a run without twist has none.
Synthetic twist (`with_twist`)."""

from __future__ import annotations

import numpy as np
import pytest

from gallop_viz.analysis.twist import TWIST_MARKER_M, twist_marker
from gallop_viz.sinks.base import run_batches_to_sinks
from gallop_viz.viser.sink import ViserSink
from solver import load_scenario, simulate
from tests.gallop_viz.analysis.test_twist_summary import with_twist
from tests.gallop_viz.viser.test_viser_sink import Client, Keep, server  # noqa: F401


def _run(server, twist: bool = True, t_end_s: float = 0.5):  # noqa: F811
    sim = simulate(load_scenario("thesis-asym").with_overrides(t_end_s=t_end_s, cells_per_span=20))
    keep, sink = Keep(), ViserSink(server)
    batches = sim.batches(size=16)
    for _ in run_batches_to_sinks(sim.info(), with_twist(batches) if twist else batches, [keep, sink], sim.stats):
        pass
    return keep.frames, sink


def test_marker_readouts_and_plot_are_the_frames(server):  # noqa: F811
    client = Client(server.get_port())
    try:
        client.pump(0.3)
        frames, sink = _run(server)
        client.pump(1.5)
    finally:
        client.close()
    last = frames[-1]
    mid = last.cable_xyz[0, last.cable_xyz.shape[1] // 2]  # 21 points: the middle one
    want = twist_marker(mid[None], np.array([last.twist_mid_deg]))
    got = client.points["/line/twist"].reshape(-1, 2, 3)
    np.testing.assert_array_equal(got, want.astype(np.float32))
    assert sink._twist.mid.value == round(last.twist_mid_deg, 3)
    assert sink._twist.label.text == f"twist {last.twist_mid_deg:+.2f} deg"
    assert "/line/twist_label" in client.nodes
    assert sink._twist.largest.value == round(last.twist_max_deg, 3)
    series = sink._twist.series  # every frame (fewer than PLOT_MAX)
    np.testing.assert_array_equal(series, [[f.t_s, f.twist_max_deg, f.twist_mid_deg] for f in frames])
    t, top, low = sink._twist.plot.data
    np.testing.assert_array_equal(np.stack([t, top, low], axis=1), series)


def test_marker_follows_the_exaggeration_with_its_angle_true(server):  # noqa: F811
    frames, sink = _run(server)
    last = frames[-1]
    sink._vscale.value, sink._yscale.value = 5.0, 3.0
    sink._redraw()
    seg = np.asarray(sink._twist.marker.points, dtype=float).reshape(2, 3)
    mid = last.cable_xyz[0, 10]
    drawn = sink._rows.drawn(last.cable_xyz, 1.0, 3.0, 5.0)[0, 10]  # the cable's own drawn point
    assert seg.mean(axis=0) == pytest.approx(drawn, abs=1e-4)
    assert drawn[2] == pytest.approx(5.0 * mid[2])
    assert np.linalg.norm(seg[1] - seg[0]) == pytest.approx(5.0 * TWIST_MARKER_M, rel=1e-6)
    angle = np.degrees(np.arctan2(seg[0, 2] - seg[1, 2], seg[1, 1] - seg[0, 1]))
    assert angle == pytest.approx(last.twist_mid_deg, abs=1e-4)


def test_a_run_without_twist_has_no_marker(server):  # noqa: F811
    _, sink = _run(server, twist=False)
    assert sink._twist is None
