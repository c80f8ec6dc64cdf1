"""`gallop compare`: the measures on known differences, identical runs pass, a changed scheme fails."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gallop_viz.analysis.compare import Series, compare, failures
from gallop_viz.cli.main import main
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import run_to_sinks
from solver import Simulation, load_scenario, schemes
from solver.schemes.upwind import Upwind


def _series(t, T, geo_t=None, cable=None, name="x"):
    geo_t = np.asarray(t if geo_t is None else geo_t, dtype=float)
    if cable is None:
        s = np.linspace(0, 1, 11)
        cable = np.zeros((len(geo_t), 1, 11, 3))
        cable[..., 0] = 100 * s
    return Series(name, np.asarray(t, float), np.asarray(T, float), geo_t, cable)


def test_constant_offset_and_shift_are_measured_exactly():
    t = np.linspace(0, 10, 501)
    T = 1e4 + 3e3 * np.sin(t)
    a = _series(t, T, name="a")
    cable_b = a.cable.copy()
    cable_b[120, 0, 4, 2] -= 0.25  # one point 0.25 m lower at t = 2.4 s
    b = _series(t, T + 5.0, cable=cable_b, name="b")
    c = compare(a, b)
    assert c.aligned == "same output times"
    assert c.max_abs_N == pytest.approx(5.0, abs=1e-9) and c.rms_N == pytest.approx(5.0, abs=1e-9)
    assert c.max_rel == pytest.approx(5.0 / T.max())
    assert c.peak_a[0] == pytest.approx(13e3, rel=1e-4) and c.peak_b[0] == pytest.approx(c.peak_a[0] + 5.0)
    assert c.disp_m == pytest.approx(0.25) and c.t_disp == pytest.approx(2.4)
    assert failures(c, tol_rel=1e-3) == []
    bad = failures(c, tol_rel=1e-4, tol_abs_N=1.0, tol_disp_m=0.1)
    assert len(bad) == 3 and "5 N" in bad[0] and "0.25 m at t = 2.4 s" in bad[2]


def test_different_output_rates_are_interpolated_within_the_linear_bound():
    f = np.sin
    fine = np.linspace(0, 10, 1001)
    coarse = np.linspace(0, 10, 101)  # h = 0.1: linear interpolation error <= h^2 / 8 max|f''|
    c = compare(_series(fine, 1e3 * f(fine)), _series(coarse, 1e3 * f(coarse)))
    assert c.aligned.startswith("B interpolated")
    assert 0 < c.max_abs_N <= 1e3 * 0.1**2 / 8
    assert c.coverage_gap_s == 0.0


def test_partial_overlap_is_reported():
    t = np.linspace(0, 10, 101)
    c = compare(_series(t, np.ones_like(t)), _series(t[:51], np.ones(51)))
    assert c.t1 == pytest.approx(5.0) and c.max_abs_N == 0.0
    assert any("time ranges differ" in m for m in failures(c))
    assert failures(c, allow_partial=True) == []


def test_cable_resampled_along_s_when_grids_differ():
    t = np.array([0.0, 1.0])
    s20, s10 = np.linspace(0, 1, 21), np.linspace(0, 1, 11)
    line = lambda s: np.stack([300 * s, 0 * s, -9 * 4 * s * (1 - s)], axis=-1)  # noqa: E731
    a = _series(t, [1.0, 1.0], cable=np.broadcast_to(line(s10), (2, 1, 11, 3)).copy())
    b = _series(t, [1.0, 1.0], cable=np.broadcast_to(line(s20), (2, 1, 21, 3)).copy())
    c = compare(a, b)
    assert "re-sampled" in c.disp_note and c.disp_m < 1e-12  # the nodes of a sit on b's grid


class UpwindNudged(Upwind):
    """A 'changed scheme': the upwind step with a 1e-4 relative error in the tension it is given."""

    name = "upwind-nudged"

    def step(self, T: float, t_star: float, dt_star: float) -> None:
        super().step(T * (1 + 1e-4), t_star, dt_star)


def _record(path, **overrides):
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=5.0, cells_per_span=50, **overrides)
    sim = Simulation(sc)
    for _ in run_to_sinks(sim.info(), sim.frames(), [McapSink(path, scenario=sc, geometry_every=3)], sim.stats):
        pass
    return path


def test_compare_cli_identical_runs_pass_and_a_changed_scheme_fails(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(schemes._REGISTRY, UpwindNudged.name, UpwindNudged)
    a = _record(tmp_path / "a.mcap")
    a2 = _record(tmp_path / "a2.mcap")
    b = _record(tmp_path / "b.mcap", scheme="upwind-nudged")
    png = tmp_path / "same.png"
    assert main(["compare", str(a), str(a2), "--plot", str(png), "--tol", "0", "--tol-disp", "0"]) == 0
    out = capsys.readouterr().out
    assert "tension diff max 0 N" in out and "within tolerance" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png = tmp_path / "changed.png"
    assert main(["compare", str(a), str(b), "--plot", str(png)]) == 1
    captured = capsys.readouterr()
    assert png.stat().st_size > 10_000
    fail = [ln for ln in captured.err.splitlines() if ln.startswith("gallop: compare: FAIL")]
    assert len(fail) == 1 and "tension differs by" in fail[0] and "of the peak" in fail[0]
    size = float(fail[0].split("differs by ")[1].split(" N")[0])
    assert size > 1.0  # a 1e-4 error in the tension moves a ~20 kN history by more than a newton
    assert main(["compare", str(a), str(b), "--no-plot", "--tol", "1", "--tol-disp", "1"]) == 0
    capsys.readouterr()


def test_compare_reads_rrd_from_the_rerun_sink(tmp_path, capsys):
    rr = pytest.importorskip("rerun")
    from gallop_viz.rerun.sink import RerunSink

    sc = load_scenario("thesis-8m").with_overrides(t_end_s=2.0, cells_per_span=20)
    sim = Simulation(sc)
    stream = rr.RecordingStream("gallop-test")
    rrd = tmp_path / "a.rrd"
    stream.save(str(rrd))
    mcap = tmp_path / "a.mcap"
    sinks = [RerunSink(stream), McapSink(mcap, scenario=sc)]
    for _ in run_to_sinks(sim.info(), sim.frames(), sinks, sim.stats):
        pass
    # tensions are float64 in both; Rerun stores positions as float32 (~1e-5 m at 640 m)
    assert main(["compare", str(mcap), str(rrd), "--no-plot", "--tol", "1e-12", "--tol-disp", "1e-4"]) == 0
    out = capsys.readouterr().out
    disp = float(out.split("displacement max difference ")[1].split(" m")[0])
    assert 0 < disp < 1e-4 and not math.isnan(disp)
