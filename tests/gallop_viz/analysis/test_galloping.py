"""Galloping outputs (gallop_viz.analysis.galloping) on synthetic runs whose answers are known in closed form:
a standing sine mode whose points trace ellipses in the cross-section plane (y, z)."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest

from gallop_viz.analysis.galloping import GallopingSink, dominant_loops, extent
from gallop_viz.analysis.history import History
from gallop_viz.analysis.summary import SummarySink
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import McapSink
from gallop_viz.sinks.base import CsvSink, run_to_sinks
from solver import Frame, RunInfo, Simulation, load_scenario
from solver.run.batch import FrameBatch

OMEGA = 2.0  # rad/s of the synthetic motion
DT = math.pi / OMEGA / 20  # 20 frames per half period: the peaks of cos(OMEGA t) are sampled exactly


@pytest.fixture(scope="module")
def base_info() -> RunInfo:
    sim = Simulation(load_scenario("thesis-asym").with_overrides(cells_per_span=40, t_end_s=1.0))
    return sim.info()


def wind_info(info: RunInfo, **kw) -> RunInfo:
    return dataclasses.replace(info, **kw)


def synthetic_frames(info, n_loops=1, amp_z=1.0, amp_y=0.4, tilt=False, growth=None, t_end=40.0, **extra):
    """Span k of the line moves as r = r_static + A(t) sin(n pi s) (amp_y sin wt, amp_z cos wt) (an
    ellipse, semi-axes amp_y, amp_z at the antinodes); with `tilt` both components are cos(wt) (a
    straight stroke at atan(amp_z / amp_y)). growth=(sigma, t1): A = exp(sigma (t - t1)) up to t1,
    then 1. Strings swing across the line by y of the span ends' neighbours' mean (0 here)."""
    n, L, a = info.n_spans, info.span_m, info.string_length_m
    s = np.linspace(0.0, 1.0, info.cells_per_span + 1)
    z0 = -info.sag_m * 4.0 * s * (1.0 - s)
    shape = np.sin(n_loops * math.pi * s)
    g = info.geometry
    for j, t in enumerate(np.arange(0.0, t_end + 1e-9, DT)):
        A = 1.0 if growth is None else min(1.0, math.exp(growth[0] * (t - growth[1])))
        cz, cy = math.cos(OMEGA * t), (math.cos(OMEGA * t) if tilt else math.sin(OMEGA * t))
        cable = np.zeros((n, len(s), 3))
        for k in range(n):
            cable[k, :, 0] = (k + s) * L
            cable[k, :, 1] = A * amp_y * cy * shape
            cable[k, :, 2] = z0 + A * amp_z * cz * shape
        pivots = g.tower_top[1:-1].copy()
        ends = pivots - [0.0, 0.0, a]
        yield Frame(
            step=j,
            t_s=float(t),
            t_star=float(t) * info.omega_ref,
            tension_N=info.static_tension_N,
            tension_star=info.mu,
            energy_J=1000.0,
            energy_star=1.0,
            slack=False,
            cable_xyz=cable,
            string_pivot_xyz=pivots,
            string_end_xyz=ends,
            string_swing_deg=np.zeros(n - 1),
            support_pull_N=np.ones(n - 1),
            y_drift_star=0.0,
            **{k: (v(t) if callable(v) else v) for k, v in extra.items()},
        )


def run(info, frames, sinks=None):
    g = GallopingSink()
    for _ in run_to_sinks(info, frames, [g, *(sinks or [])]):
        pass
    return g


def test_ellipse_amplitudes_and_where_they_occur(base_info):
    g = run(base_info, synthetic_frames(base_info, amp_z=1.5, amp_y=0.4))
    for r in g.results():
        # an ellipse of semi-axes 0.4 (y) and 1.5 (z) at mid-span: extents 0.8 and 3.0, major axis vertical
        assert r.vertical_m == pytest.approx(3.0, rel=1e-9)
        assert r.horizontal_m == pytest.approx(0.8, rel=1e-3)  # sin(wt) peaks sampled within 1 - cos(pi/40)
        assert r.total_m == pytest.approx(3.0, rel=1e-9)
        assert r.total_at_m == pytest.approx(base_info.span_m / 2)
        assert r.vertical_at_m == r.horizontal_at_m == r.total_at_m
        assert r.loops == 1 and r.loops_share == pytest.approx(1.0, abs=1e-6)
        assert r.trend == "steady" and r.onset_s is None


def test_tilted_stroke_total_is_its_length(base_info):
    # y = 1.0 cos, z = 1.0 cos: a 45-degree stroke of length 2 sqrt(2) at mid-span
    g = run(base_info, synthetic_frames(base_info, amp_z=1.0, amp_y=1.0, tilt=True, t_end=10.0))
    r = g.results()[0]
    assert r.vertical_m == pytest.approx(2.0) and r.horizontal_m == pytest.approx(2.0)
    assert r.total_m == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-3)  # 36 directions: at most 0.1 % low


@pytest.mark.parametrize("n_loops", [2, 3])
def test_dominant_loops_and_worst_point_at_an_antinode(base_info, n_loops):
    g = run(base_info, synthetic_frames(base_info, n_loops=n_loops, t_end=10.0))
    r = g.results()[0]
    assert r.loops == n_loops
    antinodes = [(2 * j + 1) * base_info.span_m / (2 * n_loops) for j in range(n_loops)]
    assert min(abs(r.total_at_m - x) for x in antinodes) < 1e-9


def test_dominant_loops_of_a_mixture():
    s = np.linspace(0.0, 1.0, 81)
    t = np.linspace(0.0, 10.0, 200)[:, None]
    d = np.zeros((200, 81, 2))
    d[..., 1] = 0.6 * np.sin(2 * math.pi * s) * np.cos(t) + 0.3 * np.sin(math.pi * s) * np.cos(1.3 * t)
    n, share = dominant_loops(d)
    assert n == 2
    assert share == pytest.approx(0.36 / (0.36 + 0.09), rel=0.03)  # mean squares of the two modes


def test_onset_of_a_growing_motion(base_info):
    sigma, t1 = 0.2, 25.0
    g = run(base_info, synthetic_frames(base_info, growth=(sigma, t1), t_end=40.0))
    r = g.results()[0]
    assert r.trend == "grows"
    # the worst point first reaches half the final semi-amplitude once A(t) >= 1/2, at the next peak of cos
    t_half = t1 - math.log(2.0) / sigma
    assert t_half <= r.onset_s <= t_half + math.pi / OMEGA
    assert "onset t = " in "\n".join(g.lines())


def test_decaying_motion_has_no_onset(base_info):
    frames = synthetic_frames(base_info, growth=(-0.1, 0.0), t_end=40.0)  # A = exp(-0.1 t)
    r = run(base_info, frames).results()[0]
    assert r.trend == "decays" and r.onset_s is None
    assert r.final_m < 0.05 * r.early_m


def test_extent_of_a_circle_is_its_diameter_in_every_direction():
    th = np.linspace(0.0, 2 * math.pi, 721)
    v, h, tot = extent(np.column_stack([0.5 * np.cos(th), 0.5 * np.sin(th)]))
    assert v == pytest.approx(1.0) and h == pytest.approx(1.0) and tot == pytest.approx(1.0)


def test_clamp_tension_and_rated_strength(base_info):
    info = wind_info(base_info, wind_speed_m_s=10.0, rated_strength_N=140e3, conductor="test-conductor")
    g = run(info, synthetic_frames(info, amp_z=0.0, amp_y=0.0, t_end=1.0))
    # parabola of sag D on span L: end slope 4 D / L, the clamp tension H sqrt(1 + (4D/L)^2) (O(ds) low)
    slope = 4.0 * info.sag_m / info.span_m
    expect = info.static_tension_N * math.sqrt(1.0 + slope**2)
    assert g.peak_clamp_N == pytest.approx(expect, rel=2e-3)
    text = "\n".join(g.lines())
    assert "wind         10 m/s" in text and "test-conductor" in text
    assert f"{100 * g.peak_clamp_N / 140e3:.1f} % of the rated strength" in text


def test_string_swing_across_the_line(base_info):
    frames = list(synthetic_frames(base_info, t_end=1.0))
    a = base_info.string_length_m
    swung = []
    for j, f in enumerate(frames):
        ang = math.radians(10.0) * j / (len(frames) - 1)  # up to 10 deg across, 0 along
        ends = f.string_pivot_xyz + [0.0, a * math.sin(ang), -a * math.cos(ang)]
        swung.append(dataclasses.replace(f, string_end_xyz=ends))
    g = run(base_info, swung)
    assert g.swing_across_deg == pytest.approx(10.0) and g.swing_deg == pytest.approx(10.0)
    assert g.swing_along_deg == pytest.approx(0.0, abs=1e-9)


def test_summary_energy_balance_subtracts_work_and_adds_damping(base_info, tmp_path):
    # E(t) = E0 + W(t) - D(t) + 2 J t / t_end of scheme error: the balance's residual is that error
    t_end = 5.0
    frames = [
        dataclasses.replace(f, energy_J=1000.0 + 30.0 * f.t_s - 10.0 * f.t_s + 2.0 * f.t_s / t_end)
        for f in synthetic_frames(base_info, t_end=t_end, work_in_J=lambda t: 30.0 * t, damping_loss_J=lambda t: 10 * t)
    ]
    summary, csv_path = SummarySink(), tmp_path / "w.csv"
    sim = Simulation(load_scenario("thesis-asym").with_overrides(cells_per_span=40, t_end_s=0.05))
    for _ in sim.frames():
        pass
    for _ in run_to_sinks(base_info, frames, [summary, CsvSink(csv_path)], sim.stats):
        pass
    d, rel, _ = summary.energy_drift()
    err = 2.0 * frames[-1].t_s / t_end
    assert d == pytest.approx(err, abs=1e-9) and rel == pytest.approx(err / 1000.0)
    energy_line = next(ln for ln in summary.lines() if ln.startswith("energy "))
    t = frames[-1].t_s
    assert f"work in {30 * t:.6g} J" in energy_line and f"damping loss {10 * t:.6g} J" in energy_line
    rows = list(csv.DictReader(csv_path.open()))
    assert float(rows[-1]["work_in_J"]) == pytest.approx(30 * t)
    assert float(rows[-1]["energy_balance_J"]) == pytest.approx(err, abs=1e-5)
    # the y-motion has semi-axis 0.4 m at mid-span: y spans [-0.4, 0.4] over the rows
    assert max(float(r["y_max_m"]) for r in rows) == pytest.approx(0.4, rel=1e-3)
    assert min(float(r["y_min_m"]) for r in rows) == pytest.approx(-0.4, rel=1e-3)


def test_mcap_round_trip_keeps_the_y_motion_and_the_energy_terms(base_info, tmp_path):
    path = tmp_path / "w.mcap"
    frames = list(synthetic_frames(base_info, t_end=3.0, work_in_J=lambda t: 5.0 * t, damping_loss_J=1.0))
    live = run(base_info, frames, [McapSink(path, geometry_every=1)])  # geometry at every frame: exact replay
    rec = open_recording(path)
    back = list(rec.frames())
    assert len(back) == len(frames)
    assert np.array_equal(back[-1].cable_xyz, frames[-1].cable_xyz)
    if "work_in_J" in Frame.__dataclass_fields__:  # once the solver's Frame carries them
        assert back[-1].work_in_J == frames[-1].work_in_J and back[-1].damping_loss_J == 1.0
    assert [m["work_in_J"] for m in rec.scalars] == [f.work_in_J for f in frames]
    replayed = run(rec.info, back)
    assert replayed.results() == live.results()


def test_batched_sink_equals_frame_by_frame():
    """GallopingSink takes batches of frames: every result equals taking them one by one (batches of 1),
    read mid-run too, whatever the batch size (the history's thinning crosses batch boundaries)."""
    sim = Simulation(load_scenario("gallop-thesis-10ms").with_overrides(t_end_s=12.0, cells_per_span=20))
    info, frames = sim.info(), list(sim.frames())
    whole = FrameBatch.of_frames(frames)
    sizes = (1, 7, 64)
    sinks = [GallopingSink() for _ in sizes]
    for g in sinks:
        g.begin(info)
        g.history.cap = 40  # thinned several times over the run
    mid = []
    for g, k in zip(sinks, sizes, strict=True):
        for a in range(0, len(frames), k):
            g.write_batch(whole.slice(a, min(a + k, len(frames))))
            if a < 50 <= a + k:
                mid.append((g.frames, g.peak_tension_N, g.swing_deg, g.results()))
    for n, *state in mid:  # mid-run, as `write` frame by frame up to the same frame
        one = GallopingSink()
        one.begin(info)
        one.history.cap = 40
        for f in frames[:n]:
            one.write(f)
        assert state == [one.peak_tension_N, one.swing_deg, one.results()]
    for g in sinks:
        g.end(sim.stats)
    keys = ("peak_tension_N", "peak_tension_t_s", "peak_clamp_N", "swing_deg", "swing_along_deg", "swing_across_deg")
    got = [([getattr(g, k) for k in keys], g.results(), g.lines(sim.stats), g.frames) for g in sinks]
    assert got[0] == got[1] == got[2] and got[0][1] and got[0][3] == len(frames)
    t = [g.trajectories()[0] for g in sinks]
    assert all(np.array_equal(t[0], x) for x in t) and len(t[0]) <= 40 and t[0][0] == frames[0].t_s


def test_history_keeps_every_stride_th_frame():
    """Frame n is kept while n is a multiple of the stride; the stride doubles when the history is full."""
    h = History(cap=10)
    n = 57
    t = np.arange(n, dtype=float)
    yz = np.zeros((n, 1, 2, 2), dtype=np.float32)
    for a, b in ((0, 3), (3, 4), (4, 30), (30, n)):
        h.extend(t[a:b], yz[a:b])
    # the per-frame rule, written out: append when n % stride == 0, thin when over cap
    kept, stride = [], 1
    for k in range(n):
        if k % stride == 0:
            kept.append(k)
            if len(kept) > 10:
                kept, stride = kept[::2], stride * 2
    assert list(h.t) == kept and h.stride == stride and len(kept) <= 10
