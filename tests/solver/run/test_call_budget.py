"""The run driver returns to Python at least every ~CALL_S of wall time (issue 19: a large grid ignored
Ctrl-C and SIGTERM for minutes), without changing a result: calls cut inside a frame's steps (steps and
no frame) give the frames, statistics and errors of an uncut run, bit for bit; and a
`gallop run` of 1e6 cells a span stops within ~2 s of SIGINT or SIGTERM with its files closed."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from solver import Simulation, load_scenario
from solver.errors import SimulationError, StabilityError
from solver.run import compiled_loop
from solver.schemes import kernels

pytest.importorskip("numba")


def _run(sc, calls: list[int] | None = None):
    sim = Simulation(sc)
    assert compiled_loop.kernel(sim) is not None
    frames, error = [], None
    try:
        for b in sim.batches(64):
            frames.extend(b.frames())
    except (StabilityError, SimulationError) as exc:
        error = str(exc)
    return sim, frames, error


def _counting(monkeypatch) -> list[int]:
    """Steps of every compiled call made from now on."""
    calls: list[int] = []
    real = compiled_loop.run_kernel

    def spy(kernel, T, n, ks, *rest):
        out = real(kernel, T, n, ks, *rest)
        calls.append(int(out[2]))
        return out

    monkeypatch.setattr(compiled_loop, "run_kernel", spy)
    return calls


@pytest.mark.parametrize("scheme", ["upwind", "ader3", "modal"])
def test_calls_of_one_step_give_the_uncut_run(monkeypatch, scheme):
    """CALL_S = 0: every call after the first (MAX_CELL_STEPS cell-steps) does one step (no frame where a
    step is not a frame's), against the default budget: every frame field and the statistics equal."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sc = load_scenario("thesis-15m").with_overrides(scheme=scheme, cells_per_span=20, t_end_s=2.0, every_steps=7)
    a, fa, ea = _run(sc)
    monkeypatch.setattr(compiled_loop, "CALL_S", 0.0)
    calls = _counting(monkeypatch)
    b, fb, eb = _run(sc)
    assert sum(calls) == b.n_steps and calls[1:] == [1] * (b.n_steps - calls[0])  # one step a call after the first
    assert ea == eb and len(fa) == len(fb) > 10
    for x, y in zip(fa, fb, strict=True):
        assert x.step == y.step and x.t_s == y.t_s
        for name in ("cable_xyz", "string_end_xyz", "support_pull_N", "scalars"):
            assert np.array_equal(getattr(x, name), getattr(y, name), equal_nan=True), (x.step, name)
    for name in ("tension_min_star", "tension_max_star", "slack_intervals_star", "unloaded_events", "steps"):
        assert getattr(a.stats, name) == getattr(b.stats, name), name


def test_the_budget_follows_the_measured_rate(monkeypatch):
    """After the first call, a call's steps are what took ~CALL_S in the one before: with frames far
    apart (every 2000 steps) and CALL_S tiny, calls are cut well below a frame's steps."""
    monkeypatch.setenv(kernels.ENV, "numba")
    sc = load_scenario("thesis-8m").with_overrides(cells_per_span=200, cfl=0.9, t_end_s=5.0, every_steps=2000)
    _run(sc)  # compiled
    monkeypatch.setattr(compiled_loop, "CALL_S", 1e-4)
    calls = _counting(monkeypatch)
    sim, frames, _ = _run(sc)
    assert sum(calls) == sim.n_steps and len(frames) == 1 + -(-sim.n_steps // 2000)
    assert len(calls) > 2 * len(frames) and max(calls[1:]) < 2000


GALLOP = [sys.executable, "-m", "gallop_viz.cli.main"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_run_of_1e6_cells_a_span_stops_within_2_s(tmp_path, sig):
    """The run is in its compiled loop (the CSV has rows past t = 0, or 20 s have passed since the MCAP
    appeared); the signal; gone within ~2 s, exit 130, both files closed: the MCAP says "interrupted",
    the CSV's rows are whole."""
    from gallop_viz.recording.reader import open_recording

    csv_path, mcap = tmp_path / "big.csv", tmp_path / "big.mcap"
    cmd = [*GALLOP, "run", "thesis-8m", "--scheme", "ader3", "--cfl", "0.9", "--cells-per-span", "1000000"]
    # 15,625 steps of 2e6 cells (minutes); 6 frames ~2,500 steps apart: one call of the old driver, ~8 s
    cmd += ["--every", "0.004s", "--t-end", "0.02"]
    cmd += ["--no-progress", "--csv", str(csv_path), "--mcap", str(mcap), "--mcap-geometry-every", "100000"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and proc.poll() is None and not mcap.exists():
            time.sleep(0.05)
        time.sleep(3.0)  # into the steps (a call of the first frame is short: its budget is 0.1 ms of steps)
        assert proc.poll() is None, proc.communicate()
        sent = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert took < 2.0, f"{took:.2f} s after the signal"
    assert "Traceback" not in err
    rec = open_recording(mcap)
    assert rec.status == "interrupted" and not rec.truncated
    with csv_path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows and all(len(r) == len(rows[0]) for r in rows)
