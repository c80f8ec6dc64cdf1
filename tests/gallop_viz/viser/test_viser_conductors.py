"""The Viser sink on a line of several conductors (issue 20, part 7): a client receives a polyline per conductor
and span at the frame's coordinates, every conductor's strings; earth wires are thinner; the closest pair is
joined by a segment as long as `pair_clearance`'s distance and labelled with it; the out-of-plane exaggeration
keeps each conductor on its arm."""

from __future__ import annotations

import numpy as np
import pytest

from gallop_viz.sinks import drawing
from gallop_viz.viser.conductors import CABLE_PX, exaggerate_y_about, polyline_segments
from solver.run.clearance import pair_clearance, pairs
from tests.gallop_viz.viser.test_viser_sink import Client, run_into, server  # noqa: F401


def test_every_conductor_and_span_is_drawn_at_the_frame_s_coordinates(server):  # noqa: F811
    client = Client(server.get_port())
    try:
        client.pump(0.5)
        sim, frames, sink = run_into(server, scenario="phase-vertical", t_end_s=1.0)
        client.pump(2.0)
    finally:
        client.close()
    g, last = sim.geometry, frames[-1]
    names = [c.name for c in g.conductors]
    for row in range(g.n_rows):
        node = f"/line/{names[g.row_conductor[row]]}/span_{g.row_span[row] + 1:02d}"
        got = client.points[node].reshape(-1, 2, 3)
        assert np.array_equal(got, polyline_segments(last.cable_xyz[row]).astype(np.float32))
    assert "/line/cable/span_01" not in client.nodes  # no one-conductor nodes beside them
    strings = client.points["/line/strings"].reshape(-1, 2, 3)
    assert strings.shape[0] == len(names) * len(g.string_towers)
    assert np.array_equal(strings, drawing.strings_segments(last).astype(np.float32))
    assert {f"/line/{n}/name" for n in names} <= client.nodes
    # earth wires thinner, each phase its own colour, the earth wire grey
    width = {n: sink._cables[names.index(n) * g.n_spans].thickness for n in names}
    assert width["EW"] == pytest.approx(drawing.EARTH_WIRE_WIDTH * CABLE_PX) and width["A"] == CABLE_PX
    rgb = {n: tuple(np.asarray(sink._cables[names.index(n) * g.n_spans].colors).reshape(-1, 3)[0]) for n in names}
    assert rgb["EW"] == drawing.EARTH_WIRE_RGB and len({rgb["A"], rgb["B"], rgb["C"]}) == 3


def test_closest_pair_is_joined_and_labelled_with_its_distance(server):  # noqa: F811
    sim, frames, sink = run_into(server, scenario="phase-vertical", t_end_s=1.0)
    g, last = sim.geometry, frames[-1]
    dist, _, _ = pair_clearance(last.cable_xyz[None], g)
    seg = np.asarray(sink._rows.clearance.segment.points).reshape(2, 3)
    assert np.linalg.norm(seg[1] - seg[0]) == pytest.approx(dist.min(), abs=1e-4)  # viser keeps float32
    i, j = pairs(g)[int(np.argmin(dist[0]))]
    text = f"{g.conductors[i].name}-{g.conductors[j].name} {dist.min():.2f} m"
    assert sink._rows.clearance.label.text == text == sink._closest.value
    assert np.allclose(sink._rows.clearance.label.position, seg.mean(axis=0), atol=1e-4)


def test_out_of_plane_exaggeration_keeps_each_conductor_on_its_arm(server):  # noqa: F811
    sim, frames, sink = run_into(server, scenario="phase-vertical", t_end_s=0.5)
    g, last = sim.geometry, frames[-1]
    sink._yscale.value = 10.0
    sink._redraw()
    for row in (0, 3, 7):  # A span 1, B span 2, EW span 2
        y0 = g.row_offset_m[row, 1]
        want = last.cable_xyz[row].copy()
        want[:, 1] = y0 + 10.0 * (want[:, 1] - y0)
        assert np.allclose(sink._cables[row].points, polyline_segments(want), atol=1e-3)
        assert np.allclose(np.asarray(sink._cables[row].points)[0, 0, 1], y0, atol=1e-6)  # still at its clamp
    # the segment's ends are exaggerated the same way as their conductors, the label's distance stays true
    dist = pair_clearance(last.cable_xyz[None], g)[0]
    assert sink._rows.clearance.label.text.endswith(f"{dist.min():.2f} m")
    # on a line of one conductor, about y = 0: what exaggerate_y did
    xyz = np.array([[[1.0, 0.2, -3.0]]])
    assert np.array_equal(exaggerate_y_about(xyz, 7.0, 0.0), drawing.exaggerate_y(xyz, 7.0))


def test_section_panels_hold_each_conductor_s_trajectory_at_the_span_s_worst_point(server):  # noqa: F811
    """Beside the line, a panel per span: each conductor's last positions at the span's worst point so far (the
    vertical peak-to-peak recomputed from the frames), drawn PANEL_SCALE x about the panel's centre, facing -y."""
    from gallop_viz.viser.sections import PANEL_SCALE

    sim, frames, sink = run_into(server, scenario="phase-vertical", t_end_s=2.0)
    g, panels = sim.geometry, sink._sections
    cable = np.stack([f.cable_xyz for f in frames])
    z = cable[..., 2]
    spread = np.maximum.accumulate(z, axis=0) - np.minimum.accumulate(z, axis=0)
    for k in range(g.n_spans):
        rows = np.flatnonzero(g.row_span == k)
        worst = np.argmax(spread[:, rows].max(axis=1), axis=1)  # (F,) after each frame
        assert panels.tracker.point[k] == worst[-1]
        for handle, row in zip(panels.trails[k], rows, strict=True):
            pts = np.asarray(handle.points)  # (T - 1, 2, 3) segments, oldest first
            yz = cable[np.arange(len(frames)), row, worst, 1:][-len(pts) - 1 :]
            want = PANEL_SCALE * (yz - panels.centre)
            assert np.allclose(pts[:, 0, 1:], want[:-1], atol=1e-4) and np.allclose(pts[-1, 1, 1:], want[-1], atol=1e-4)
            assert np.all(pts[..., 0] == 0.0)  # in the panel's plane
        assert panels.frames[k].position[0] < 0.0  # before the line's first tower
    # the panel's local y (across the line) is the scene's +x: seen from -y, downwind is to the right
    w, x, y, zq = panels.frames[0].wxyz
    assert np.allclose([w, x, y, zq], [np.sqrt(0.5), 0.0, 0.0, -np.sqrt(0.5)])
    eye, target = panels.camera()
    assert eye[1] < 0 and eye[0] == target[0] and eye[2] == target[2]


def test_section_panels_draw_one_method_s_ellipses_at_a_time(server):  # noqa: F811
    from gallop_viz.analysis.ellipse_check import conductor_ellipses

    sim, frames, sink = run_into(server, scenario="phase-vertical", t_end_s=0.3)
    panels, info = sink._sections, sink.info
    assert set(panels.ellipses) == {"rea", "toye", "cigre"}
    assert [h.visible for h in panels.ellipses["toye"]] == [True, True]  # Toye first, in every span's panel
    assert not any(h.visible for m in ("rea", "cigre") for h in panels.ellipses[m])
    segs = np.asarray(panels.ellipses["rea"][0].points).reshape(len(info.conductors), -1, 2, 3)
    for c, own in zip(info.conductors, segs, strict=True):
        hung = conductor_ellipses(info, c)["rea"]
        want = panels.local(hung.ellipse.outline(*hung.rest_m, n=own.shape[0] + 1))
        assert np.allclose(own[:, 0], want[:-1], atol=1e-4)
    panels.show_ellipses("cigre")
    assert all(h.visible for h in panels.ellipses["cigre"]) and not any(h.visible for h in panels.ellipses["toye"])
    panels.show_ellipses(None)
    assert not any(h.visible for hs in panels.ellipses.values() for h in hs)


def test_spacers_are_drawn_where_their_conductors_are(server):  # noqa: F811
    sim, frames, sink = run_into(server, scenario="phase-vertical-spacers", t_end_s=0.5)
    info, last = sink.info, frames[-1]
    got = np.asarray(sink._rows.spacers.points).reshape(-1, 2, 3)
    assert got.shape == (len(info.spacers), 2, 3) == (8, 2, 3)
    assert np.allclose(got, drawing.spacer_segments(info, last.cable_xyz), atol=1e-4)
    g, names = info.geometry, [c.name for c in info.geometry.conductors]
    for seg, sp in zip(got, info.spacers, strict=True):  # each end on its conductor, in its span
        for end, name in zip(seg, (sp.a, sp.b), strict=True):
            row = last.cable_xyz[names.index(name) * g.n_spans + sp.span - 1]
            assert np.min(np.linalg.norm(row - end, axis=1)) < 0.5 * g.span_lengths_m[0] / (row.shape[0] - 1) + 1e-6
        assert g.tower_top[sp.span - 1, 0] < seg[0, 0] < g.tower_top[sp.span, 0]


def test_closest_pair_plot_is_the_frames_smallest_distance(server):  # noqa: F811
    sim, frames, sink = run_into(server, scenario="phase-vertical", t_end_s=1.0)
    t, gap = sink._gap_plot.data
    want = [(f.t_s, float(np.min(f.clearance_m))) for f in frames]
    assert np.allclose(t, [w[0] for w in want]) and np.allclose(gap, [w[1] for w in want])
