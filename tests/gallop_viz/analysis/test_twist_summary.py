"""The twist in the summary (issue 21): the largest |twist| and when, exactly as the frames hold them, and the
dominant frequency of the mid-span twist (FFT) within one bin of a known sinusoid; the viewers' twist marker
turned nose-up (the windward end rises). Synthetic twist on a real run's frames (`with_twist`) until the solver
gives its own."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gallop_viz.analysis.summary import SummarySink
from gallop_viz.analysis.twist import TwistHistory, dominant_frequency, mid_span_point, twist_marker
from gallop_viz.sinks.base import run_batches_to_sinks
from solver import load_scenario, simulate
from solver.run.batch import FrameBatch

F_HZ, AMP_DEG = 1.3911, 2.5  # docs/torsion.md section 7: f_th1 of GJ 159, I 2e-4 on the thesis span


def synthetic_twist(t_s: np.ndarray, f_hz: float = F_HZ, amp_deg: float = AMP_DEG) -> np.ndarray:
    """(K, 2): the mid-span twist amp sin(2 pi f t) + a small third harmonic, the largest |twist| 1.2 x |mid|."""
    mid = amp_deg * np.sin(2 * np.pi * f_hz * t_s) + 0.1 * amp_deg * np.sin(2 * np.pi * 3 * f_hz * t_s)
    return np.stack([1.2 * np.abs(mid), mid], axis=1)


def with_twist(batches, f_hz: float = F_HZ, amp_deg: float = AMP_DEG):
    """The batches with `synthetic_twist` at their times (copies of the solver's reused arrays)."""
    for b in batches:
        b = FrameBatch(
            *(None if a is None else np.array(a) for a in (getattr(b, f.name) for f in dataclasses.fields(b)))
        )
        yield dataclasses.replace(b, twist_deg=synthetic_twist(b.t_s, f_hz, amp_deg))


def bare_batch(t_s: np.ndarray, twist: np.ndarray | None) -> FrameBatch:
    k = len(t_s)
    scalars = np.zeros((k, 11))
    scalars[:, 2] = t_s
    return FrameBatch(np.zeros((k, 1, 3, 3)), *(np.zeros((k, 0, 3)),) * 2, *(np.zeros((k, 0)),) * 2, scalars,
                      twist_deg=twist)  # fmt: skip


def test_dominant_frequency_of_a_sinusoid_is_within_one_bin():
    for f, dt, n in [(1.3911, 0.01, 2000), (4.1733, 0.02, 1000), (0.23, 0.05, 3000)]:
        t = np.arange(n) * dt
        got, df = dominant_frequency(t, 0.7 + 3.0 * np.sin(2 * np.pi * f * t + 0.4))  # an offset: not the peak
        assert df == pytest.approx(1.0 / (n * dt))
        assert abs(got - f) < df, (f, got, df)
    # non-uniform times are sampled onto the median step
    t = np.sort(np.concatenate([np.arange(0, 10, 0.01), [3.005, 7.0051]]))
    got, df = dominant_frequency(t, np.sin(2 * np.pi * 2.0 * t))
    assert abs(got - 2.0) < df
    assert math.isnan(dominant_frequency(t, np.full(len(t), 1.5))[0])  # constant: no oscillation
    assert math.isnan(dominant_frequency(t[:3], t[:3])[0])


def test_history_keeps_the_exact_largest_twist_and_when_across_batches():
    t = np.arange(4000) * 0.005  # 20 s
    twist = synthetic_twist(t)
    h = TwistHistory()
    for lo in range(0, len(t), 333):  # batches of uneven size
        h.add(bare_batch(t[lo : lo + 333], twist[lo : lo + 333]))
    h.add(bare_batch(t[:5] + 99.0, None))  # frames without twist are skipped
    i, j = int(np.argmax(twist[:, 0])), int(np.argmax(np.abs(twist[:, 1])))
    assert h.peak_deg == twist[i, 0] and h.t_peak_s == t[i]
    assert h.mid_peak_deg == abs(twist[j, 1]) and h.t_mid_peak_s == t[j]
    line = h.lines()[0]
    f = float(line.split("dominant frequency ")[1].split(" Hz")[0])
    assert abs(f - F_HZ) < 1.0 / 20.0
    assert f"largest {twist[i, 0]:.3f} deg at t = {t[i]:.3f} s" in line
    assert TwistHistory().lines() == []  # a run without twist: no line


def test_summary_of_a_run_with_twist_has_the_twist_line():
    """A real run's frames with a synthetic twist: the summary's line names the frames' own largest |twist|."""
    sim = simulate(load_scenario("thesis-steady").with_overrides(t_end_s=10.0, cells_per_span=20))
    info, summary, kept = sim.info(), SummarySink(), []
    for b in run_batches_to_sinks(info, with_twist(sim.batches(size=64)), [summary], sim.stats):
        kept.append(b)
    t = np.concatenate([b.t_s for b in kept])
    twist = np.concatenate([b.twist_deg for b in kept])
    i = int(np.argmax(twist[:, 0]))
    [line] = [x for x in summary.lines() if x.startswith("twist ")]
    assert f"largest {twist[i, 0]:.3f} deg at t = {t[i]:.3f} s" in line
    f = float(line.split("dominant frequency ")[1].split(" Hz")[0])
    assert abs(f - F_HZ) < 1.0 / (t[-1] - t[0])
    # without twist, no line
    sim = simulate(load_scenario("thesis-steady").with_overrides(t_end_s=1.0, cells_per_span=20))
    summary = SummarySink()
    for _ in run_batches_to_sinks(sim.info(), sim.batches(), [summary], sim.stats):
        pass
    assert not [x for x in summary.lines() if x.startswith("twist ")]


def test_the_marker_is_turned_nose_up_about_its_centre():
    centre = np.array([[160.0, 0.3, -9.0], [10.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    segs = twist_marker(centre, np.array([0.0, 30.0, -90.0]), length_m=2.0)
    assert segs.shape == (3, 2, 3)
    np.testing.assert_allclose(segs.mean(axis=1), centre, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1), 2.0)
    np.testing.assert_allclose(segs[:, :, 0], centre[:, :1].repeat(2, 1))  # in the y-z plane
    np.testing.assert_allclose(segs[0], [[160.0, -0.7, -9.0], [160.0, 1.3, -9.0]], atol=1e-12)  # across the line
    # 30 deg nose-up: the windward end (-y) up by sin 30, in by cos 30
    np.testing.assert_allclose(segs[1, 0], [10.0, -math.cos(math.radians(30)), 0.5], atol=1e-12)
    np.testing.assert_allclose(segs[2, 0], [0.0, 0.0, -1.0], atol=1e-12)  # -90: windward end straight down


def test_mid_span_point():
    cable = np.arange(2 * 2 * 5 * 3, dtype=float).reshape(2, 2, 5, 3)
    np.testing.assert_array_equal(mid_span_point(cable), cable[:, 0, 2])
    even = cable[:, :, :4]
    np.testing.assert_array_equal(mid_span_point(even), 0.5 * (even[:, 0, 1] + even[:, 0, 2]))
