"""The viewers show the wind and each span's galloping-ellipse trail; the PNG is written.

Synthetic runs from tests/test_galloping.py (a sine mode tracing known ellipses, wind fields set)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rerun as rr

from gallop_viz.analysis.galloping import GallopingSink
from gallop_viz.analysis.trails import Trails
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks import drawing
from gallop_viz.sinks.base import run_to_sinks
from gallop_viz.viser.sink import ViserSink, polyline_segments
from tests.gallop_viz.analysis.test_galloping import base_info, synthetic_frames, wind_info  # noqa: F401 (fixture)
from tests.gallop_viz.rerun.test_rerun_sink import read_columns
from tests.gallop_viz.viser.test_viser_sink import server  # noqa: F401 (fixture)


def feed(info, frames, sinks):
    for _ in run_to_sinks(info, frames, sinks):
        pass


def test_trail_follows_the_worst_point(base_info):  # noqa: F811
    info = wind_info(base_info, wind_speed_m_s=10.0)
    frames = list(synthetic_frames(info, amp_z=1.0, amp_y=0.5, t_end=30.0))
    trails = Trails(info, trail_s=5.0)
    for f in frames:
        trails.update(f)
    mid = info.cells_per_span // 2
    assert list(trails.worst()) == [mid] * info.n_spans
    pts = trails.points()[0]
    assert len(pts) == trails.capacity == math.ceil(5.0 / (info.dt_s * info.every_steps))
    want = np.array([f.cable_xyz[0, mid] for f in frames[-trails.capacity :]])
    assert np.array_equal(pts, want)
    assert trails.amplitude_m() == pytest.approx([2.0] * info.n_spans)


def test_rerun_shows_wind_and_trails(base_info, tmp_path):  # noqa: F811
    info = wind_info(base_info, wind_speed_m_s=12.0)
    frames = list(synthetic_frames(info, amp_z=1.0, amp_y=0.5, t_end=8.0))
    rec = rr.RecordingStream("gallop-test-wind")
    path = tmp_path / "w.rrd"
    rec.save(str(path))
    g = GallopingSink()
    feed(info, frames, [RerunSink(rec), g])
    cols = read_columns(path)
    wind = cols["/world/wind"]
    assert wind["static:Arrows3D:labels"] == [["wind 12 m/s"]]
    vec = np.array(wind["static:Arrows3D:vectors"][0][0])
    assert vec[0] == 0 and vec[2] == 0 and vec[1] > 0  # along +y
    trail = cols["/world/span_01/ellipse"]["LineStrips3D:strips"]
    assert len(trail) == len(frames)
    mid = info.cells_per_span // 2
    last = np.array(trail[-1][0], dtype=np.float32)
    cap = Trails(info).capacity
    want = np.array([f.cable_xyz[0, mid] for f in frames[-cap:]], dtype=np.float32)
    assert np.array_equal(last, want)
    amp = cols["/galloping/span_02"]["Scalars:scalars"]
    assert amp[-1][0] == pytest.approx(g.results()[1].total_m)


def test_rerun_two_d_run_without_wind_logs_no_trail(base_info, tmp_path):  # noqa: F811
    frames = list(synthetic_frames(base_info, amp_y=0.0, t_end=2.0))
    rec = rr.RecordingStream("gallop-test-2d")
    path = tmp_path / "n.rrd"
    rec.save(str(path))
    feed(base_info, frames, [RerunSink(rec)])
    cols = read_columns(path)
    assert "/world/wind" not in cols and "/world/span_01/ellipse" not in cols
    assert drawing.wind_arrow(base_info) is None


def test_viser_wind_trail_and_out_of_plane_exaggeration(server, base_info):  # noqa: F811
    info = wind_info(base_info, wind_speed_m_s=10.0)
    frames = list(synthetic_frames(info, amp_z=1.0, amp_y=0.5, t_end=6.0))
    sink = ViserSink(server, fps=1e6)
    feed(info, frames, [sink])
    mid = info.cells_per_span // 2
    trail = sink._trail_lines[0]
    assert trail.visible
    pts = sink.trails.points()[0]
    assert np.allclose(trail.points, polyline_segments(pts), atol=1e-4)
    sink._yscale.value = 10.0
    sink._redraw()
    big = drawing.exaggerate_y(frames[-1].cable_xyz, 10.0)
    assert np.allclose(sink._cables[0].points, polyline_segments(big[0]), atol=1e-3)
    assert np.allclose(np.asarray(sink._trail_lines[0].points)[-1, 1, 1], 10.0 * frames[-1].cable_xyz[0, mid, 1])
    assert "/line/wind" in server.scene._handle_from_node_name


def test_ellipse_png_from_the_cli(tmp_path, capsys):
    from gallop_viz.cli.main import main

    png = tmp_path / "e.png"
    argv = ["run", "thesis-asym", "--t-end", "3", "--cells-per-span", "20", "--no-progress"]
    assert main([*argv, "--ellipse-png", str(png)]) == 0
    out = capsys.readouterr().out
    assert f"ellipse      {png}" in out and "galloping    span" not in out  # still air, in-plane: none (issue 19)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_ellipse_png_bad_folder_is_one_line_error(tmp_path, capsys):
    from gallop_viz.cli.main import main

    code = main(["run", "thesis-asym", "--t-end", "0.1", "--ellipse-png", str(tmp_path / "no" / "e.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("gallop: error: --ellipse-png")
