"""The ellipse check of a run of several conductors (issue 20, part 3): each conductor's REA, Toye and CIGRE
ellipses hung from its wire at rest, and whether those of each pair overlap; in the summary below the pair's
simulated closest approach, and in --ellipse-png."""

from __future__ import annotations

import tomllib

import pytest

from gallop_viz.analysis.ellipse_check import conductor_ellipses, pair_checks
from gallop_viz.cli.main import main
from solver import simulate
from solver.model.ellipses import cigre_tb322, rea_single_loop, toye_double_loop
from solver.scenario import parse_scenario

LINE = """
name = "pair"
[line]
span_m = 320.0
sag_m = 9.0
n_spans = 2
diameter_m = 0.03
[run]
t_end_s = 0.5
[[conductor]]
name = "A"
[[conductor]]
name = "B"
"""


def _info(b_keys: str):
    return simulate(parse_scenario(tomllib.loads(LINE + b_keys), "pair")).info()


def test_side_by_side_in_still_air_the_gap_is_the_spacing_less_the_minor_axis():
    info = _info("attach_y_m = 10.0\n")
    (checks,) = pair_checks(info)
    rea, toye, cigre = rea_single_loop(9.0), toye_double_loop(320.0, 9.0), cigre_tb322(9.0, 0.03)
    assert not any(c.overlap for c in checks.values())
    assert checks["rea"].distance_m == pytest.approx(10.0 - rea.minor_m, abs=1e-6)
    assert checks["toye"].distance_m == pytest.approx(10.0 - toye.minor_m, abs=1e-6)
    assert checks["cigre"].distance_m == pytest.approx(10.0 - cigre.minor_m, abs=1e-6)


def test_the_wire_at_rest_is_where_the_span_hangs():
    info = _info("attach_y_m = 10.0\nattach_z_m = 4.0\n")
    hung = conductor_ellipses(info, info.conductors[1])
    assert hung["rea"].rest_m == pytest.approx((10.0, 4.0 - 9.0))  # mid-span, still air
    assert hung["toye"].rest_m == pytest.approx((10.0, 4.0 - 0.75 * 9.0))  # quarter span


def test_stacked_closer_than_the_major_axis_overlaps():
    (checks,) = pair_checks(_info("attach_z_m = 6.0\nattach_y_m = 0.5\n"))
    assert checks["rea"].overlap and checks["cigre"].overlap  # 11.55 m and 7.8 m majors against 6 m
    assert checks["rea"].distance_m < 0.0


def test_the_summary_and_the_figure_of_phase_vertical(tmp_path, capsys):
    png = tmp_path / "e.png"
    assert main(["run", "phase-vertical", "--t-end", "30", "--no-progress", "--ellipse-png", str(png)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("clearance"))
    assert lines[k + 1].startswith("ellipses     " + lines[k].split()[1].rstrip(":"))
    assert "REA overlap (by " in lines[k + 1] and "Toye " in lines[k + 1] and "CIGRE " in lines[k + 1]
    assert png.stat().st_size > 20_000 and "each conductor's orbit" in out
