"""The Rerun sink on a line of several conductors (issue 20, part 7), read back from the .rrd: an entity per
conductor and span holding that row of every frame, each conductor's strings and sections' tensions, the closest
pair's segment as long as `pair_clearance`'s distance and labelled with it, earth wires thinner; the view frames
the worst span with every conductor in it."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from gallop_viz.rerun.layout import CABLE_RADIUS
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.rerun.view import choose_view
from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate
from solver.run.batch import FrameBatch
from solver.run.clearance import pair_clearance, pair_names, pairs
from solver.run.frames import section_key
from tests.gallop_viz.rerun.test_rerun_sink import Keep, read_columns


@pytest.fixture(scope="module")
def vertical(tmp_path_factory):
    """phase-vertical (3 phases + 1 earth wire, 2 spans) for 3 s, logged in batches of 7 frames."""
    sim = simulate(load_scenario("phase-vertical").with_overrides(t_end_s=3.0))
    info = sim.info()
    path = tmp_path_factory.mktemp("rrd") / "pv.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id="pv")
    rec.set_sinks(rr.FileSink(str(path)))
    keep, sink = Keep(), RerunSink(rec, batch=7)
    for _ in run_batches_to_sinks(info, sim.batches(size=7), [keep, sink], sim.stats):
        pass
    return keep, sink, read_columns(path)


def test_every_conductor_and_span_has_its_entity_with_that_row_of_every_frame(vertical):
    keep, _, cols = vertical
    g, frames = keep.info.geometry, keep.frames
    names = [c.name for c in g.conductors]
    assert names == ["A", "B", "C", "EW"] and g.n_rows == 8
    for row in range(g.n_rows):
        c, k = int(g.row_conductor[row]), int(g.row_span[row])
        strips = cols[f"/world/{names[c]}/span_{k + 1:02d}/cable"]["LineStrips3D:strips"]
        assert len(strips) == len(frames) > 20
        for f, got in zip(frames, strips, strict=True):
            assert np.array_equal(np.array(got[0], dtype=np.float32), f.cable_xyz[row].astype(np.float32))
    # the rows hang from their own conductor's arm: at the towers, the attachment heights of the scenario
    first = np.array(cols["/world/B/span_01/cable"]["LineStrips3D:strips"][0][0])
    assert first[0, 1:] == pytest.approx([4.5, 4.5], abs=1e-4)  # B: 4.5 m across, 4.5 m up
    assert "/world/span_01/cable" not in cols  # no one-conductor entities beside them


def test_each_conductor_s_strings_and_tension(vertical):
    keep, _, cols = vertical
    g, frames, info = keep.info.geometry, keep.frames, keep.info
    n_str = len(g.string_towers)
    for c, place in enumerate(g.conductors):
        strips = cols[f"/world/{place.name}/strings"]["LineStrips3D:strips"]
        for f, got in zip(frames, strips, strict=True):
            own = slice(c * n_str, (c + 1) * n_str)
            want = np.stack([f.string_pivot_xyz[own], f.string_end_xyz[own]], axis=1).astype(np.float32)
            assert np.array_equal(np.array(got, dtype=np.float32), want)
    assert len(info.sections) == 4  # one section per conductor
    for k, sec in enumerate(info.sections):
        series = cols[f"/tension/{section_key(sec, k)}"]
        assert [v[0] for v in series["Scalars:scalars"]] == [f.section_tension_N[k] for f in frames]
        assert sec.conductor in series["static:SeriesLines:names"][0][0]
    assert {"/tension/A", "/tension/B", "/tension/C", "/tension/EW"} <= set(cols)


def test_closest_pair_segment_is_pair_clearance_s_distance_and_is_labelled_with_it(vertical):
    keep, _, cols = vertical
    g, frames = keep.info.geometry, keep.frames
    dist, _, ends = pair_clearance(np.stack([f.cable_xyz for f in frames]), g)
    seg = np.array([row[0] for row in cols["/world/clearance"]["LineStrips3D:strips"]])  # (frames, 2, 3)
    assert seg.shape == (len(frames), 2, 3)
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    assert np.allclose(length, dist.min(axis=1), atol=1e-4)  # float32 points ~600 m from the origin
    labels = [row[0] for row in cols["/world/clearance"]["LineStrips3D:labels"]]
    names = pair_names(g)
    for label, d in zip(labels, dist, strict=True):
        i, j = pairs(g)[int(np.argmin(d))]
        assert label == f"{g.conductors[i].name}-{g.conductors[j].name} {d.min():.2f} m"
    assert [v[0] for v in cols["/clearance/min"]["Scalars:scalars"]] == list(dist.min(axis=1))
    for p, name in enumerate(names):
        assert [v[0] for v in cols[f"/clearance/{name}"]["Scalars:scalars"]] == list(dist[:, p])
    # at rest the closest pair of phase-vertical is two phases 4.5 m apart vertically, 0.5 m across
    assert labels[0].split()[0] in ("A-B", "B-C") and dist[0].min() == pytest.approx(np.hypot(4.5, 0.5), rel=0.01)


def test_earth_wires_are_thinner_and_grey(vertical):
    _, _, cols = vertical
    phase = cols["/world/A/span_01/cable"]["static:LineStrips3D:radii"][0][0]
    earth = cols["/world/EW/span_02/cable"]["static:LineStrips3D:radii"][0][0]
    assert phase == CABLE_RADIUS and earth == pytest.approx(drawing.EARTH_WIRE_WIDTH * CABLE_RADIUS)
    assert abs(earth) < abs(phase)
    grey = (drawing.EARTH_WIRE_RGB[0] << 24) | (drawing.EARTH_WIRE_RGB[1] << 16) | (drawing.EARTH_WIRE_RGB[2] << 8)
    assert {c[0] for c in cols["/world/EW/span_01/cable"]["LineStrips3D:colors"]} == {grey | 0xFF}
    colours = {cols[f"/world/{n}/span_01/cable"]["LineStrips3D:colors"][0][0] for n in "ABC"}
    assert len(colours) == 3 and grey | 0xFF not in colours  # each phase its own colour


def test_scale_goes_on_each_conductor_and_the_clearance(vertical):
    _, sink, cols = vertical
    k = sink.view.factor
    for path in ("/world/A", "/world/EW", "/world/clearance", "/world/towers"):
        assert cols[path]["static:Transform3D:scale"][-1][0] == pytest.approx([1.0, k, k])


def test_view_frames_the_worst_row_s_span_with_every_conductor_in_it():
    info = simulate(load_scenario("phase-vertical").with_overrides(t_end_s=0.2)).info()
    g = info.geometry
    d = np.zeros(g.n_rows)
    d[5] = 2.0  # C span 2 moves most
    view = choose_view(info, d, "auto", start=False)
    assert view.span == 1 and view.where == "C span 2"
    # the drawn depth (the top arm down to C's sag, 9.5 m below its attachment at 0 m) and the spread across
    # (0 .. 4.5 m, plus the motion) stay within half the span, as the sag alone does on a line of one
    depth = g.tower_top[1, 2] - (0.0 - 9.5)
    assert depth == pytest.approx(23.0)
    # 0.1 x 320 / 2 = 16 from the motion; the depth caps it at 0.5 x 320 / 23 = 6.96, the spread at
    # 0.5 x 320 / (4.5 + 2 x 2) = 18.8: 5, the largest 1-2-5 step below 6.96 (a line of one would take 10)
    assert view.factor == 5.0
    assert drawing.auto_exaggeration(320.0, 9.5, 2.0) == 10.0
    eye, target = view.camera
    assert target[0] == pytest.approx(480.0)  # the middle of span 2
    # the band framed reaches from above the highest arm to below the lowest conductor, drawn
    half = np.tan(np.radians(0.5 * drawing.VIEW_FOV_DEG)) * np.linalg.norm(eye - target)
    top, bottom = view.factor * (g.tower_top[1, 2] + 2.0), view.factor * (-9.5 - 2.0)
    assert target[2] + half >= top and target[2] - half <= bottom


def test_one_conductor_batches_keep_their_entities(tmp_path):
    sim = simulate(load_scenario("thesis-asym").with_overrides(t_end_s=0.5))
    info, frames = sim.info(), list(sim.frames())
    path = tmp_path / "one.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id="one")
    rec.set_sinks(rr.FileSink(str(path)))
    for _ in run_batches_to_sinks(info, iter([FrameBatch.of_frames(frames)]), [RerunSink(rec)]):
        pass
    world = {e for e in read_columns(path) if e.startswith("/world")}
    assert not any(e.startswith("/orbit") or e.startswith("/clearance") for e in read_columns(path))
    assert world == {"/world", "/world/ground", "/world/towers", "/world/cross_arms", "/world/span_01",
                     "/world/span_02", "/world/span_01/cable", "/world/span_02/cable", "/world/strings",
                     "/world/exaggeration"}  # fmt: skip


def test_closest_pair_from_the_frames_distances_is_the_full_computation(vertical):
    """The viewers take the closest pair from the frames' distances (`clearance_m`) and compute its closest points
    alone: the same pair, distance, place and points as `pair_clearance` over every pair."""
    keep, _, _ = vertical
    g, frames = keep.info.geometry, keep.frames
    cable = np.stack([f.cable_xyz for f in frames])
    known = np.stack([f.clearance_m for f in frames])
    dist, where, ends = pair_clearance(cable, g)
    assert np.array_equal(known, dist)  # the solver's distances are pair_clearance's
    fast, full = drawing.closest_pair(cable, g, known), drawing.closest_pair(cable, g)
    for a, b in zip(fast, full, strict=True):
        assert np.array_equal(a, b)
    best = np.argmin(dist, axis=1)
    f = np.arange(len(best))
    assert np.array_equal(full[1], dist[f, best]) and np.array_equal(full[3], ends[f, best])
    assert np.array_equal(full[2], where[f, best])


def test_orbit_view_holds_each_conductor_at_its_span_s_worst_point(vertical):
    """orbit/span_k/<name>: at every frame, the conductor's (y, z) at the point of span k where some conductor's
    vertical peak-to-peak so far is largest (recomputed here from the frames), in the section's plane x = 0."""
    keep, sink, cols = vertical
    g, frames = keep.info.geometry, keep.frames
    cable = np.stack([f.cable_xyz for f in frames])  # (F, R, P, 3)
    z = cable[..., 2]
    spread = np.maximum.accumulate(z, axis=0) - np.minimum.accumulate(z, axis=0)  # (F, R, P) so far
    for k in range(g.n_spans):
        rows = np.flatnonzero(g.row_span == k)
        worst = np.argmax(spread[:, rows].max(axis=1), axis=1)  # (F,)
        for c, row in enumerate(rows):
            entity = f"/orbit/span_{k + 1:02d}/{g.conductors[c].name}"
            got = np.array([p[0] for p in cols[entity]["Points3D:positions"]])
            want = np.concatenate([np.zeros((len(frames), 1)), cable[np.arange(len(frames)), row, worst, 1:]], axis=1)
            assert np.array_equal(got, want.astype(np.float32))
        # the rest markers sit at the conductors' rest positions at the last worst point, named with its place
        rest = np.array(cols[f"/orbit/span_{k + 1:02d}/rest"]["static:Points3D:positions"][-1])
        y0, z0 = drawing.rest_shape_m(keep.info, cable.shape[2])
        assert np.allclose(rest[:, 1:], np.stack([y0[rows, 0], z0[rows, worst[-1]]], axis=1), atol=1e-5)
        at = worst[-1] / (cable.shape[2] - 1) * g.span_lengths_m[k]
        assert cols[f"/orbit/span_{k + 1:02d}/names"]["static:Points3D:labels"][-1][0] == f"A at {at:.0f} m"
    assert sink.orbit.point.tolist() == [
        int(np.argmax(spread[-1][g.row_span == k].max(axis=0))) for k in range(g.n_spans)
    ]


@pytest.mark.parametrize(("name", "elevation"), [("phase-vertical", 8.0), ("phase-horizontal", 30.0)])
def test_conductors_side_by_side_are_seen_from_above(name, elevation):
    """Stacked phases are seen across the line from 8 deg up; phases side by side (7 m apart across, all at one
    height) from 30 deg, or the near one would hide the others."""
    info = simulate(load_scenario(name).with_overrides(t_end_s=0.2)).info()
    eye, target = choose_view(info, np.zeros(info.geometry.n_rows), "auto", start=True).camera
    d = eye - target
    assert d[0] == pytest.approx(0.0) and d[1] < 0  # from upwind, square to the line
    assert np.degrees(np.arctan2(d[2], -d[1])) == pytest.approx(elevation)


def test_orbit_view_draws_each_conductor_s_ellipses_where_the_design_check_hangs_them(vertical):
    """orbit/span_k/ellipses/<method>: one outline per conductor, each the ellipse of analysis.ellipse_check hung
    from its wire at rest (the same boundary, in the section's plane), the upper end of Toye's above that wire."""
    from gallop_viz.analysis.ellipse_check import conductor_ellipses

    keep, _, cols = vertical
    info = keep.info
    for method in ("rea", "toye", "cigre"):
        strips = cols[f"/orbit/span_02/ellipses/{method}"]["static:LineStrips3D:strips"][-1]
        assert len(strips) == len(info.conductors)
        for c, strip in zip(info.conductors, strips, strict=True):
            hung = conductor_ellipses(info, c)[method]
            want = hung.ellipse.outline(*hung.rest_m, n=len(strip))
            got = np.array(strip)
            assert np.all(got[:, 0] == 0.0) and np.allclose(got[:, 1:], want, atol=1e-5)
            top = got[:, 2].max()
            up = hung.ellipse.major_m - hung.ellipse.lower_end_below_rest_m  # above the wire along the major axis
            assert top == pytest.approx(hung.rest_m[1] + up * np.cos(np.radians(hung.ellipse.tilt_deg)), abs=0.05)


def test_spacers_are_drawn_between_their_conductors_with_their_forces(tmp_path):
    """phase-vertical-spacers: world/spacers holds a segment per spacer, its ends on the two conductors' rows of
    its span at its position (between the frame's points), as long as the spacer holds (its length at the start);
    spacers/<label> is each spacer's force, as the frames give it."""
    sim = simulate(load_scenario("phase-vertical-spacers").with_overrides(t_end_s=2.0))
    info = sim.info()
    path = tmp_path / "sp.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id="sp")
    rec.set_sinks(rr.FileSink(str(path)))
    keep = Keep()
    for _ in run_batches_to_sinks(info, sim.batches(size=9), [keep, RerunSink(rec)], sim.stats):
        pass
    cols, frames, g = read_columns(path), keep.frames, info.geometry
    assert len(info.spacers) == 8
    segs = np.array(cols["/world/spacers"]["LineStrips3D:strips"])  # (F, S, 2, 3)
    assert segs.shape == (len(frames), 8, 2, 3)
    names = [c.name for c in g.conductors]
    p = frames[0].cable_xyz.shape[1]
    for k, sp in enumerate(info.spacers):
        u = sp.position_m / g.span_lengths_m[sp.span - 1] * (p - 1)
        i, w = int(u), u - int(u)
        for e, name in enumerate((sp.a, sp.b)):
            row = names.index(name) * g.n_spans + sp.span - 1
            want = [(1 - w) * f.cable_xyz[row, i] + w * f.cable_xyz[row, min(i + 1, p - 1)] for f in frames]
            assert np.allclose(segs[:, k, e], np.array(want), atol=1e-4)
        length = np.linalg.norm(segs[:, k, 1] - segs[:, k, 0], axis=1)
        # held at its length (the static one; the start's perturbation is taken back over the first second)
        late = np.array([f.t_s >= 1.0 for f in frames])
        assert length[late] == pytest.approx(sp.length_m, rel=0.02)  # the solver holds its cell, we draw between points
        force = cols[f"/spacers/{sp.label.replace(' ', '_')}"]["Scalars:scalars"]
        assert [v[0] for v in force] == [float(f.spacer_force_N[k]) for f in frames]
    assert cols["/world/spacers"]["static:LineStrips3D:radii"][0][0] < 0  # UI points: visible at any zoom
