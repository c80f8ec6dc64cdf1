"""The Rerun view's exaggeration and camera (issue 20, part 7): the `auto` factor's rule in hand-worked
numbers, the camera that frames one span across the line, the recording's scale transform (points and
tensions stay true), the span chosen at the start and at the end, and `--exaggerate`'s bad values."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from gallop_viz.rerun.sink import RerunSink
from gallop_viz.rerun.view import choose_view
from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import run_to_sinks
from solver import LineGeometry, load_scenario, simulate
from tests.gallop_viz.rerun.test_rerun_sink import Keep, read_columns

GALLOP = str(Path(sys.executable).with_name("gallop"))


# -- the factor ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("x", "want"),
    [(0.3, 1.0), (1.0, 1.0), (1.99, 1.0), (2.0, 2.0), (4.99, 2.0), (5.0, 5.0), (11.6, 10.0), (17.8, 10.0), (99, 50)],
)
def test_nice_floor_is_the_largest_1_2_5_step_not_above(x, want):
    assert drawing.nice_floor(x) == want


def test_auto_factor_draws_the_largest_displacement_as_a_tenth_of_the_span():
    # 320 m span, 9 m sag: a 2.76 m displacement -> 0.1 x 320 / 2.76 = 11.6 -> 10 (sag cap 0.5 x 320 / 9 = 17.8)
    assert drawing.auto_exaggeration(320.0, 9.0, 2.76) == 10.0
    assert drawing.auto_exaggeration(320.0, 9.0, 6.0) == 5.0  # 5.33
    assert drawing.auto_exaggeration(320.0, 9.0, 32.0) == 1.0  # already a tenth of the span: true size
    assert drawing.auto_exaggeration(320.0, 9.0, 0.5) == 10.0  # 64, but the drawn sag stops at half the span: 17.8
    assert drawing.auto_exaggeration(320.0, 1.0, 0.2) == 50.0  # 160, capped at AUTO_MAX
    # at rest (below 1 % of the sag, 9 cm): true size, the noise is not blown up
    assert drawing.auto_exaggeration(320.0, 9.0, 0.089) == 1.0
    assert drawing.auto_exaggeration(320.0, 9.0, 0.0) == 1.0


def test_with_wind_the_start_expects_half_the_rea_envelope():
    info = simulate(load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=0.2)).info()
    amplitude, source = drawing.expected_amplitude_m(info, 0.1)
    assert amplitude == pytest.approx(0.5 * (1.25 * 9.0 + 0.3048))  # REA/Davison major axis, D = 9 m
    assert "REA" in source
    assert drawing.expected_amplitude_m(info, 7.0)[0] == 7.0  # a larger initial displacement wins
    still = simulate(load_scenario("thesis-8m").with_overrides(t_end_s=0.2)).info()
    assert drawing.expected_amplitude_m(still, 0.1) == (0.1, "initial displacement 0.1 m")


def test_displacement_from_rest_is_the_distance_to_the_static_parabola():
    info = simulate(load_scenario("thesis-8m").with_overrides(t_end_s=0.2)).info()
    s = np.linspace(0.0, 1.0, 41)
    cable = np.zeros((2, 41, 3))
    cable[..., 0] = s * 320.0
    cable[..., 2] = -9.0 * 4.0 * s * (1.0 - s)  # the static shape: D Y0*(s)
    assert np.allclose(drawing.displacement_from_rest_m(info, cable), 0.0, atol=1e-12)
    cable[1, 20, 2] += 2.0
    cable[1, 20, 1] = 1.5
    assert drawing.displacement_from_rest_m(info, cable) == pytest.approx([0.0, 2.5])  # 3-4-5 x 0.5
    assert drawing.displacement_from_rest_m(info, np.stack([cable, cable])).shape == (2, 2)


def test_the_scale_transform_is_viser_s_vertical_and_out_of_plane_exaggeration():
    xyz = np.random.default_rng(1).normal(size=(2, 7, 3)) * [100.0, 2.0, 5.0]
    scaled = xyz * np.asarray(drawing.scene_scale(4.0, 3.0))
    assert np.allclose(drawing.exaggerate_scene(xyz, 4.0, 3.0), scaled)
    assert np.allclose(drawing.exaggerate_scene(xyz, 1.0, 3.0), drawing.exaggerate_y(xyz, 3.0))  # Viser's helper
    assert np.array_equal(drawing.exaggerate_scene(xyz, 1.0, 1.0), xyz)


# -- the camera ------------------------------------------------------------------------------------------
def angle_deg(eye, target, point) -> float:
    a, b = np.asarray(target) - eye, np.asarray(point) - eye
    return math.degrees(math.acos(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b)))


def test_span_camera_frames_the_span_from_across_the_line():
    g = LineGeometry.build(3, 320.0, 3.0)
    k, sag, amp, factor = 1, 9.0, 2.76, 10.0
    eye, target = drawing.span_camera(g, k, sag, amp, drawing.scene_scale(factor, factor))
    x0, x1 = g.tower_top[k, 0], g.tower_top[k + 1, 0]
    assert target[0] == pytest.approx(0.5 * (x0 + x1)) and target[1] == 0.0
    assert eye[0] == pytest.approx(target[0]) and eye[1] < 0  # across the line, from upwind (-y)
    top_z = factor * (max(g.tower_top[k, 2], g.tower_top[k + 1, 2]) + amp)
    bottom_z = factor * (min(g.tower_top[k, 2], g.tower_top[k + 1, 2]) - sag - amp)
    assert target[2] == pytest.approx(0.5 * (top_z + bottom_z))
    # hand numbers: the span (320 m) is wider than the band (10 x 17.52 m), so it sets the distance:
    # 1.15 x 160 / tan(22.5 deg) = 444.2 m, 8 degrees above the horizontal
    distance = 1.15 * 160.0 / math.tan(math.radians(22.5))
    assert np.linalg.norm(eye - target) == pytest.approx(distance)
    assert math.degrees(math.atan2(eye[2] - target[2], -eye[1])) == pytest.approx(8.0)
    # both towers' attachments and the band's ends are inside the 45-degree view, and the span fills it
    ends = [np.array([x0, 0.0, target[2]]), np.array([x1, 0.0, target[2]])]
    for p in [*ends, np.array([target[0], 0.0, top_z]), np.array([target[0], 0.0, bottom_z])]:
        assert angle_deg(eye, target, p) < 22.5
    assert angle_deg(eye, target, ends[0]) > 22.5 / 1.2


def test_a_tall_drawing_sets_the_distance_by_its_height():
    g = LineGeometry.build(2, 100.0, 3.0)
    eye, target = drawing.span_camera(g, 0, 9.0, 5.0, (1.0, 20.0, 20.0))
    half = 0.5 * 20.0 * ((3.0 + 5.0) - (0.0 - 9.0 - 5.0))  # 220 m > 50 m of half span
    assert np.linalg.norm(eye - target) == pytest.approx(1.15 * half / math.tan(math.radians(22.5)))


# -- the sink --------------------------------------------------------------------------------------------
def record(name: str, tmp_path: Path, t_end_s: float, **kw):
    sim = simulate(load_scenario(name).with_overrides(t_end_s=t_end_s))
    path = tmp_path / f"{name}.rrd"
    rec = rr.RecordingStream("gallop-test", recording_id="view")
    rec.set_sinks(rr.FileSink(str(path)))
    keep, sink = Keep(), RerunSink(rec, **kw)
    for _ in run_to_sinks(sim.info(), sim.frames(), [keep, sink], sim.stats):
        pass
    return keep, sink, path


def test_the_drawing_is_scaled_and_the_data_stay_true(tmp_path):
    keep, sink, path = record("thesis-asym", tmp_path, 1.0, exaggerate=5.0)
    cols = read_columns(path)
    for entity in ("/world/span_01", "/world/span_02", "/world/towers", "/world/strings", "/world/ground"):
        assert cols[entity]["static:Transform3D:scale"][-1] == [[1.0, 5.0, 5.0]], entity
    assert "/world/wind" not in cols  # no wind here; the arrow is never scaled anyway
    got = np.asarray([strip[0] for strip in cols["/world/span_02/cable"]["LineStrips3D:strips"]])
    want = np.asarray([f.cable_xyz[1] for f in keep.frames], dtype=np.float32)
    assert np.array_equal(got, want)  # the points are the solver's, unscaled
    assert [v[0] for v in cols["/tension/horizontal"]["Scalars:scalars"]] == [f.tension_N for f in keep.frames]
    assert "x5 in height and across" in cols["/world/exaggeration"]["static:Points3D:labels"][-1][0]
    assert "x5" in sink.view.note() and "--exaggerate" in sink.view.note()


def test_thesis_asym_starts_on_the_released_span_and_auto_draws_9_m_x2(tmp_path):
    keep, sink, path = record("thesis-asym", tmp_path, 1.0)
    info = keep.info
    start = choose_view(info, drawing.displacement_from_rest_m(info, keep.frames[0].cable_xyz), "auto", start=True)
    assert start.span == 1  # span 2 released 9 m above its rest shape, span 1 at rest
    # 9 m from rest: 0.1 x 320 / 9 = 3.6 -> 2
    assert start.factor == 2.0 and start.amplitude_m == pytest.approx(9.0, rel=2e-3)  # to the model's eps^2
    peak = np.max([drawing.displacement_from_rest_m(info, f.cable_xyz) for f in keep.frames], axis=0)
    final = choose_view(info, peak, "auto", start=False)
    assert (sink.view.span, sink.view.factor) == (final.span, final.factor)
    assert sink.view.factor == drawing.auto_exaggeration(320.0, 9.0, float(peak.max()))
    assert cols_scale(path) == [[1.0, sink.view.factor, sink.view.factor]]
    assert f"span {final.span + 1}" in sink.view.note()


def cols_scale(path: Path):
    return read_columns(path)["/world/span_01"]["static:Transform3D:scale"][-1]


def test_a_line_at_rest_is_drawn_true_size_on_its_middle_span(tmp_path):
    keep, sink, _ = record("thesis-steady", tmp_path, 0.5)
    assert sink.view.factor == 1.0 and sink.view.label == "drawn true size"
    assert sink.view.span == (keep.info.n_spans - 1) // 2


def test_the_run_prints_the_factor(tmp_path):
    rrd = tmp_path / "out.rrd"
    r = subprocess.run(
        [GALLOP, "run", "thesis-asym", "--t-end", "0.5", "--rrd", str(rrd), "--exaggerate", "20", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("rerun "))
    assert "drawn x20 in height and across the line" in line and "tension and plots true" in line


# -- bad values ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "extra", "says"),
    [
        ("0.5", ["--rrd"], "--exaggerate must be auto or a number >= 1, got '0.5'"),
        ("0", ["--rrd"], "got '0'"),
        ("nan", ["--rrd"], "got 'nan'"),
        ("inf", ["--rrd"], "got 'inf'"),
        ("big", ["--rrd"], "got 'big'"),
        ("5", [], "--exaggerate is for the Rerun drawing: give it with --viewer rerun or --rrd"),
    ],
)
def test_bad_exaggerate_is_one_line_and_status_2(value, extra, says, tmp_path):
    rrd = tmp_path / "out.rrd"
    args = [GALLOP, "run", "thesis-8m", "--t-end", "0.2", "--exaggerate", value, "--no-progress"]
    if extra:
        args += ["--rrd", str(rrd)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.startswith("gallop: error: ") and r.stderr.count("\n") == 1 and says in r.stderr, r.stderr
    assert not rrd.exists()


def test_an_rrd_replay_refuses_exaggerate(tmp_path):
    rrd = tmp_path / "a.rrd"
    rrd.write_bytes(b"")
    r = subprocess.run([GALLOP, "replay", str(rrd), "--exaggerate", "5"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "cannot honour --exaggerate" in r.stderr and r.stderr.count("\n") == 1, r.stderr
