"""`gallop compare` with the twist (issue 21): each twist column compared as the tension is (max |diff| relative
to A's largest |twist|, RMS, both largest |twist|), B interpolated onto A's times when they differ; a twist in one
run only fails; .mcap and .rrd recordings carry it."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from gallop_viz.analysis.compare import Series, compare, failures, report_lines
from gallop_viz.cli.compare import load_series
from gallop_viz.cli.main import main
from gallop_viz.recording.sink import McapSink
from gallop_viz.rerun.sink import RerunSink
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate
from tests.gallop_viz.analysis.test_twist_summary import synthetic_twist, with_twist


def _series(t, twist, name="x", T=None):
    t = np.asarray(t, float)
    T = np.full(len(t), 1e4) if T is None else T
    return Series(name, t, T, t[:0], None, twist=twist)


def test_an_offset_in_the_mid_span_twist_is_measured_exactly():
    t = np.linspace(0.0, 10.0, 1001)
    tw = synthetic_twist(t)
    b_tw = tw.copy()
    b_tw[400, 1] += 0.05  # 0.05 deg at t = 4 s
    c = compare(_series(t, tw, "a"), _series(t, b_tw, "b"))
    top, mid = c.twist
    assert (top.column, mid.column) == ("twist_max_deg", "twist_mid_deg")
    assert top.max_abs_deg == 0.0 and top.rms_deg == 0.0
    assert mid.max_abs_deg == pytest.approx(0.05, abs=1e-12) and mid.t_max_abs == pytest.approx(4.0)
    peak = np.abs(tw[:, 1]).max()
    assert mid.max_rel == pytest.approx(0.05 / peak) and mid.peak_a[0] == peak
    assert mid.rms_deg == pytest.approx(0.05 / np.sqrt(len(t)))
    assert failures(c, tol_rel=1e-6) == [
        f"twist_mid_deg differs by {mid.max_abs_deg:.6g} deg at t = 4 s = {mid.max_rel:.3g} of A's largest |twist| "
        f"{peak:.6g} deg (tolerance 1e-06)"
    ]
    assert failures(c, tol_rel=0.05 / peak * 1.001) == []
    assert any(line.startswith("twist_mid_deg") and "diff max 0.05 deg" in line for line in report_lines(c))


def test_b_on_other_times_is_interpolated_onto_a_s():
    ta, tb = np.linspace(0.0, 10.0, 1001), np.linspace(0.0, 10.0, 2001)
    lin = lambda t: np.stack([0.5 * t, -0.3 * t], axis=1)  # noqa: E731 - linear: interpolation exact
    c = compare(_series(ta, lin(ta)), _series(tb, lin(tb) + [0.0, 0.01]))
    assert c.twist[0].max_abs_deg == pytest.approx(0.0, abs=1e-12)
    assert c.twist[1].max_abs_deg == pytest.approx(0.01, abs=1e-12)


def test_twist_in_one_run_only_fails():
    t = np.linspace(0.0, 1.0, 11)
    c = compare(_series(t, synthetic_twist(t)), _series(t, None))
    assert c.twist == () and c.twist_note == "twist recorded in A only"
    assert failures(c) == ["twist recorded in A only: the runs do not both have [torsion]"]
    assert compare(_series(t, None), _series(t, None)).twist_note == ""
    assert failures(compare(_series(t, None), _series(t, synthetic_twist(t)))) == [
        "twist recorded in B only: the runs do not both have [torsion]"
    ]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """The same run with a synthetic twist as .mcap and .rrd, and with twice the twist as .mcap."""
    tmp = tmp_path_factory.mktemp("cmp")
    sc = load_scenario("thesis-asym").with_overrides(t_end_s=1.0, cells_per_span=20)
    for name, amp in (("a", 2.0), ("b", 4.0)):
        sim = simulate(sc)
        sinks = [McapSink(tmp / f"{name}.mcap", scenario=sc, announce=False)]
        if name == "a":
            rec = rr.RecordingStream("gallop-test", recording_id="cmp")
            rec.set_sinks(rr.FileSink(str(tmp / "a.rrd")))
            sinks.append(RerunSink(rec, batch=16))
        for _ in run_batches_to_sinks(sim.info(), with_twist(sim.batches(size=16), amp_deg=amp), sinks, sim.stats):
            pass
    return tmp


def test_recordings_carry_the_twist_to_compare(recordings, capsys):
    tmp = recordings
    a, rrd, b = load_series(tmp / "a.mcap"), load_series(tmp / "a.rrd"), load_series(tmp / "b.mcap")
    np.testing.assert_array_equal(a.twist, synthetic_twist(a.t, amp_deg=2.0))
    np.testing.assert_array_equal(rrd.twist, a.twist)  # Rerun's scalars are float64
    c = compare(a, b)
    assert c.twist[1].max_abs_deg == pytest.approx(np.abs(a.twist[:, 1]).max(), rel=1e-12)  # 2x - 1x = 1x
    assert main(["compare", str(tmp / "a.mcap"), str(tmp / "a.rrd"), "--no-plot", "--tol-disp", "1e-4"]) == 0
    assert main(["compare", str(tmp / "a.mcap"), str(tmp / "b.mcap"), "--no-plot"]) == 1
    err = capsys.readouterr().err
    assert "FAIL twist_mid_deg differs by" in err and "FAIL twist_max_deg differs by" in err
    assert "tension differs" not in err  # the same run but for the twist


def test_series_of_frames_carry_the_twist():
    sim = simulate(load_scenario("thesis-asym").with_overrides(t_end_s=0.3, cells_per_span=20))
    frames = [f for b in with_twist(sim.batches(size=8)) for f in b.frames()]
    s = Series.from_frames("x", frames)
    np.testing.assert_array_equal(s.twist, synthetic_twist(s.t))
    plain = Series.from_frames("y", list(simulate(load_scenario("thesis-asym").with_overrides(t_end_s=0.3)).frames()))
    assert plain.twist is None


def test_the_plot_has_a_twist_panel_when_both_runs_twist(tmp_path):
    import matplotlib.image

    from gallop_viz.analysis.compare import plot

    t = np.linspace(0.0, 10.0, 201)
    a, b = _series(t, synthetic_twist(t)), _series(t, synthetic_twist(t, amp_deg=3.0))
    plot(compare(a, b), tmp_path / "tw.png")
    plot(compare(_series(t, None), _series(t, None)), tmp_path / "plain.png")
    tall, plain = matplotlib.image.imread(tmp_path / "tw.png"), matplotlib.image.imread(tmp_path / "plain.png")
    assert tall.shape[0] == 900 and plain.shape[0] == 650  # 9 and 6.5 inches at 100 dpi: one more panel
