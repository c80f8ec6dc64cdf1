"""Clearance between conductors (issue 20, part 2): the pair distance of `pair_clearance` against exact
geometry and a dense brute force; the CSV's clearance columns, the recording's and the sweep's are the frames'
pair distances; the summary names the closest pair with its minimum, time and spacing at rest."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from gallop_viz.analysis.clearance import static_spacing_m
from gallop_viz.cli.main import main
from gallop_viz.recording.reader import open_recording
from gallop_viz.sweep.run import run_case
from solver import load_scenario, simulate
from solver.run.clearance import pair_clearance, pair_names
from solver.run.frames import ConductorPlace, LineGeometry
from solver.scenario import scenario_to_dict


def _geometry(n_conductors: int, n_spans: int = 1) -> LineGeometry:
    places = tuple(ConductorPlace(f"C{k}", float(k), 0.0, 3.0) for k in range(n_conductors))
    return LineGeometry.from_spans(np.full(n_spans, 100.0), 3.0, conductors=places)


def _line(x, y, z):
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def _dense_min(u: np.ndarray, v: np.ndarray, refine: int = 60) -> float:
    """Smallest distance between two polylines (P, 3), each refined into `refine` points a segment."""
    t = np.linspace(0.0, 1.0, refine, endpoint=False)[None, :, None]

    def fine(p):
        return np.concatenate([(p[:-1, None] + t * (p[1:] - p[:-1])[:, None]).reshape(-1, 3), p[-1:]])

    a, b = fine(u), fine(v)
    return float(min(np.linalg.norm(a[i : i + 500, None] - b[None], axis=-1).min() for i in range(0, len(a), 500)))


def test_parallel_cables_are_their_offset_apart():
    x = np.linspace(0.0, 100.0, 21)
    cable = np.stack([_line(x, 0.0, -0.2 * x), _line(x + 1.3, 3.0, 4.0 - 0.2 * (x + 1.3))])[None]
    # straight, sloping, shifted along themselves: (0, 3, 4) apart with the along-line part 4 sin(atan 0.2) off
    slope = np.array([1.0, 0.0, -0.2]) / np.hypot(1.0, 0.2)
    offset = np.array([0.0, 3.0, 4.0])
    dist, where, ends = pair_clearance(cable, _geometry(2))
    assert dist[0, 0] == pytest.approx(np.linalg.norm(offset - (offset @ slope) * slope), abs=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ends[0, 0, 1] - ends[0, 0, 0]), dist[0, 0], rtol=1e-12)


def test_a_cable_crossing_anothers_height_between_points():
    """v falls through u's height between two points, 0.5 m to the side: the distance there is 0.5 m, which the
    points alone (every 5 m along the line) miss."""
    x = np.linspace(0.0, 100.0, 21)
    u, v = _line(x, 0.0, 0.0), _line(x, 0.5, 1.0 - 2.0 * (x - 2.5) / 100.0)  # crosses z = 0 at x = 52.5
    dist = pair_clearance(np.stack([u, v])[None], _geometry(2))[0][0, 0]
    points = np.linalg.norm(u[:, None] - v[None], axis=-1).min()
    assert points > 0.5 + 1e-3
    assert dist == pytest.approx(0.5, abs=1e-12)
    assert _dense_min(u, v) == pytest.approx(0.5, abs=1e-3)


def test_galloping_like_cables_match_a_dense_brute_force():
    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 100.0, 41)
    s = x / 100.0
    g = _geometry(3, n_spans=1)
    cables = []
    for _ in range(4):
        rows = []
        for k in range(3):
            a = rng.normal(0.0, 1.5, 3)
            z = -8 * 4 * s * (1 - s) + a[0] * np.sin(np.pi * s) + a[1] * np.sin(2 * np.pi * s) + 2.0 * k
            y = 1.5 * k + a[2] * np.sin(np.pi * s)
            rows.append(_line(x + 0.3 * a[0] * np.sin(2 * np.pi * s), y, z))
        cables.append(rows)
    cable = np.array(cables)  # (4 frames, 3 rows, P, 3)
    dist, _, ends = pair_clearance(cable, g)
    for f in range(4):
        for k, (i, j) in enumerate([(0, 1), (0, 2), (1, 2)]):
            exact = _dense_min(cable[f, i], cable[f, j])
            assert exact - 1e-3 <= dist[f, k] <= exact  # the dense points are a finer polyline's, never closer
            assert np.linalg.norm(ends[f, k, 1] - ends[f, k, 0]) == pytest.approx(dist[f, k], rel=1e-12)


def test_the_spacing_at_rest():
    info = simulate(load_scenario("phase-horizontal").with_overrides(t_end_s=0.5)).info()
    static = dict(zip(pair_names(info.geometry), static_spacing_m(info), strict=True))
    assert static["A_B"] == pytest.approx(7.0, abs=1e-12) and static["A_C"] == pytest.approx(14.0, abs=1e-12)
    assert static["EW1_EW2"] == pytest.approx(9.0, abs=1e-12)  # the same sag: parallel
    # an earth wire 9 m above and 2.5 m in from a phase, sagging less: closest at the towers, where the distance
    # from the phase's clamp to the earth wire's first segment is below the clamps' sqrt(9^2 + 2.5^2)
    assert 9.0 < static["A_EW1"] < np.hypot(9.0, 2.5)


def test_the_csv_the_recording_the_summary_and_the_sweep_agree(tmp_path, capsys):
    out, rec = tmp_path / "v.csv", tmp_path / "v.mcap"
    args = ["run", "phase-vertical", "--t-end", "12", "--no-progress", "--csv", str(out), "--mcap", str(rec)]
    assert main(args) == 0
    text = capsys.readouterr().out
    rows = list(csv.DictReader(open(out)))
    sim = simulate(load_scenario("phase-vertical").with_overrides(t_end_s=12.0))
    info = sim.info()
    names = pair_names(info.geometry)
    assert names == ["A_B", "A_C", "A_EW", "B_C", "B_EW", "C_EW"]
    cols = np.array([[float(r[f"clearance_{n}_m"]) for n in names] for r in rows])
    np.testing.assert_allclose([float(r["clearance_min_m"]) for r in rows], cols.min(axis=1), rtol=1e-8)
    frames = np.concatenate([pair_clearance(b.cable_xyz, info.geometry)[0] for b in sim.batches()])
    np.testing.assert_allclose(cols, frames, rtol=2e-8)  # the CSV writes 9 digits
    np.testing.assert_array_equal(open_recording(rec).clearance_m, frames)
    k, f = divmod(int(np.argmin(frames.T)), len(frames))  # the closest pair and frame
    line = next(ln for ln in text.splitlines() if ln.startswith("clearance"))
    assert line.startswith(f"clearance    {names[k].replace('_', '-')}: {frames[f, k]:.3f} m at t = ")
    assert f"at rest {static_spacing_m(info)[k]:.3f} m" in line
    row = run_case(scenario_to_dict(load_scenario("phase-vertical").with_overrides(t_end_s=12.0)), "v")
    assert row["status"] == "ok", row["error"]
    assert row["min_clearance_m"] == pytest.approx(frames.min(), rel=1e-12)
    assert row["min_clearance_B_C_m"] == pytest.approx(frames[:, 3].min(), rel=1e-12)
    assert row["A_peak_tension_N"] > 0 and "EW_peak_tension_N" in row


def test_one_conductor_has_no_clearance_columns(tmp_path):
    out = tmp_path / "a.csv"
    assert main(["run", "thesis-steady", "--t-end", "1", "--no-progress", "--csv", str(out)]) == 0
    head = next(csv.reader(open(out)))
    assert not [h for h in head if h.startswith("clearance")]
