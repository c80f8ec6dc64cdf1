"""The sinks' fast paths write what the plain ones wrote: batched CSV rows equal row-by-row ones
whatever the batches, and the in-plane shortcut of the galloping trails equals the full projection.
(The MCAP sink's: tests/gallop_viz/recording/test_mcap_sink.py; the Rerun sink's:
tests/gallop_viz/rerun/test_rerun_batches.py.)"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gallop_viz.analysis.galloping import TINY_M
from gallop_viz.analysis.trails import Trails
from gallop_viz.sinks.base import CsvSink, batch_lines, run_batches_to_sinks, run_to_sinks
from solver import Simulation, load_scenario
from solver.run.batch import FrameBatch
from tests.gallop_viz.analysis.test_galloping import base_info, synthetic_frames, wind_info  # noqa: F401 (fixture)


def run(name: str, t_end_s: float, n_spans: int | None = None):
    sc = load_scenario(name)
    if n_spans is not None:
        line = sc.line.__class__(**{**sc.line.__dict__, "n_spans": n_spans})
        sc = sc.__class__(**{**sc.__dict__, "line": line, "initial": sc.initial[:n_spans]})
    sim = Simulation(sc.with_overrides(t_end_s=t_end_s))
    return sim, list(sim.frames())


@pytest.fixture(scope="module")
def plane_run():
    return run("thesis-asym", 1.0)  # 2-D, starts slack


@pytest.fixture(scope="module")
def wind_run():
    return run("gallop-thesis-10ms", 6.0)  # 3-D with wind


# -- CSV ----------------------------------------------------------------------------------------
def frame_row(f, first=None, towers: bool = False, ground_z: float = math.nan) -> list[str]:
    """One CSV row, frame by frame in Python floats (the reference of `batch_lines`): energy_balance_J =
    E - E0 - W_in + D_loss since the `first` frame (default f); ground_clearance_min_m the lowest point above
    `ground_z`; with `towers` every tower's three loads after (as a CsvSink writes them: `csv_towers`, every
    tower of a short line)."""
    first = f if first is None else first
    work = float(getattr(f, "work_in_J", 0.0))
    loss = float(getattr(f, "damping_loss_J", 0.0))
    balance = f.energy_J - first.energy_J - (work - getattr(first, "work_in_J", 0.0))
    balance += loss - getattr(first, "damping_loss_J", 0.0)
    y = f.cable_xyz[..., 1]
    z = f.cable_xyz[..., 2]
    swing = float(np.max(np.abs(f.string_swing_deg))) if f.string_swing_deg.size else 0.0
    pull = float(np.min(f.support_pull_N)) if f.support_pull_N.size else math.nan
    return [
        f"{f.t_s:.9g}",
        f"{f.t_star:.9g}",
        str(f.step),
        f"{f.tension_N:.9g}",
        f"{f.tension_star:.12g}",
        f"{f.energy_J:.12g}",
        f"{f.energy_star:.12g}",
        str(int(f.slack)),
        f"{float(z.min()):.6g}",
        f"{float(z.max()):.6g}",
        f"{swing:.6g}",
        f"{pull:.6g}",
        f"{f.y_drift_star:.3g}",
        f"{float(y.min()):.6g}",
        f"{float(y.max()):.6g}",
        f"{work:.12g}",
        f"{loss:.12g}",
        f"{balance:.6g}",
        f"{float(z.min()) - ground_z:.6g}",
    ] + ([f"{x:.9g}" for x in np.asarray(f.tower_load_N).ravel().tolist()] if towers else [])


def frame_rows(frames, first=None) -> list[list[str]]:
    return [ln.split(",") for ln in batch_lines(FrameBatch.of_frames(frames), first)] if frames else []


@pytest.mark.parametrize("which", ["plane_run", "wind_run"])
def test_csv_rows_in_batches_equal_row_by_row(which, request, tmp_path):
    sim, frames = request.getfixturevalue(which)
    assert frame_rows(frames[3:9], frames[0]) == [frame_row(f, frames[0]) for f in frames[3:9]]
    assert frame_rows(frames[:4]) == [frame_row(f, frames[0]) for f in frames[:4]] and frame_rows([]) == []
    path = tmp_path / "run.csv"
    for _ in run_to_sinks(sim.info(), iter(frames), [CsvSink(path, flush_every=7)], sim.stats):
        pass
    lines = path.read_text().splitlines()
    assert len(lines) == len(frames) + 1
    assert lines[-1] == ",".join(frame_row(frames[-1], frames[0], towers=True, ground_z=sim.geometry.ground_z))


@pytest.mark.parametrize("size", [1, 5, 64, 10_000])
def test_csv_of_batches_is_the_csv_of_frames(wind_run, tmp_path, size):
    """Any cut of the run into batches writes the same file, with the rows of `frame_row`."""
    sim, frames = wind_run
    whole = FrameBatch.of_frames(frames)
    batches = [whole.slice(a, min(a + size, len(frames))) for a in range(0, len(frames), size)]
    path = tmp_path / f"b{size}.csv"
    for _ in run_batches_to_sinks(sim.info(), batches, [CsvSink(path, flush_every=7)], sim.stats):
        pass
    lines = path.read_text().splitlines()
    ground = sim.geometry.ground_z
    assert lines[1:] == [",".join(frame_row(f, frames[0], towers=True, ground_z=ground)) for f in frames]


def test_csv_interrupted_run_keeps_the_rows_held_back(plane_run, tmp_path):
    sim, frames = plane_run
    path = tmp_path / "run.csv"
    sink = CsvSink(path, flush_every=50)
    gen = run_to_sinks(sim.info(), iter(frames), [sink], sim.stats)
    for _ in range(12):
        next(gen)
    gen.close()  # like Ctrl-C: `end` runs
    assert len(path.read_text().splitlines()) == 13


# -- trails: the in-plane shortcut ----------------------------------------------------------------
class ReferenceTrails(Trails):
    """The projection of every frame (the code before the in-plane shortcut)."""

    def update(self, f):
        xyz = np.asarray(f.cable_xyz, dtype=float)
        p = np.einsum("dc,npc->dnp", self._dirs, xyz[..., 1:3])
        if self._pmin is None:
            self._pmin, self._pmax = p.copy(), p.copy()
            self._ring = np.zeros((self.capacity, *xyz.shape))
        else:
            np.minimum(self._pmin, p, out=self._pmin)
            np.maximum(self._pmax, p, out=self._pmax)
        self._ring[self._n % self.capacity] = xyz
        self._n += 1
        self.moving = self.moving or bool(np.any(np.abs(xyz[..., 1]) > TINY_M))


def test_trails_in_plane_shortcut_equals_the_full_projection(base_info):  # noqa: F811
    info = wind_info(base_info, wind_speed_m_s=10.0)
    frames = list(synthetic_frames(info, amp_z=1.0, amp_y=0.5, t_end=12.0))
    # in the plane (y = 0 exactly) for the first 40 frames, then out of it; one tiny y in between
    flat = [dataclasses.replace(f, cable_xyz=f.cable_xyz * [1.0, 0.0, 1.0]) for f in frames[:40]]
    tiny = flat[20].cable_xyz.copy()
    tiny[0, 3, 1] = TINY_M / 10
    run_ = flat[:20] + [dataclasses.replace(flat[20], cable_xyz=tiny)] + flat[21:] + frames[40:]
    for seq in (flat, run_):
        fast, ref = Trails(info, trail_s=3.0), ReferenceTrails(info, trail_s=3.0)
        for j, f in enumerate(seq):
            fast.update(f)
            ref.update(f)
            if j % 7 == 0 or j == len(seq) - 1:
                assert fast.moving == ref.moving
                assert np.array_equal(fast.worst(), ref.worst())
                assert np.array_equal(fast.amplitude_m(), ref.amplitude_m())
                assert all(np.array_equal(a, b) for a, b in zip(fast.points(), ref.points(), strict=True))
    assert not Trails(info).moving and fast.moving
