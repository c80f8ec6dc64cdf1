"""Crash safety: SIGKILL leaves a readable, truncated file; SIGTERM closes it properly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from gallop_viz.cli.main import main
from gallop_viz.recording.reader import open_recording
from gallop_viz.recording.sink import FLUSH_EVERY_S

GALLOP = [sys.executable, "-c", "from gallop_viz.cli.main import main; raise SystemExit(main())"]

# A writer that records a long run and kills itself with SIGKILL right after the frame at t >= 6 s:
# the test then knows exactly how far the writer got.
SELF_KILL = textwrap.dedent(
    """
    import os, signal, sys
    from solver import Simulation, load_scenario
    from gallop_viz.recording.sink import McapSink
    from gallop_viz.sinks.base import run_to_sinks
    sc = load_scenario("thesis-8m").with_overrides(t_end_s=60.0, cells_per_span=20)
    sim = Simulation(sc)
    for f in run_to_sinks(sim.info(), sim.frames(), [McapSink(sys.argv[1], scenario=sc)], sim.stats):
        if f.t_s >= 6.0:
            print(repr(f.t_s), flush=True)
            os.kill(os.getpid(), signal.SIGKILL)
    """
)


def _wait_for_size(path: Path, size: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    start = time.monotonic()
    while not (path.exists() and path.stat().st_size >= size):
        assert proc.poll() is None, f"writer ended early: {proc.communicate()}"
        assert time.monotonic() - start < timeout, "writer wrote nothing"
        time.sleep(0.05)


def test_sigkill_loses_at_most_the_flush_interval(tmp_path):
    path = tmp_path / "killed.mcap"
    proc = subprocess.run([sys.executable, "-c", SELF_KILL, str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL
    t_killed = float(proc.stdout.strip())
    rec = open_recording(path)
    assert rec.truncated and rec.status == "truncated"
    assert "truncated" in rec.describe_end() and "never closed" in rec.describe_end()
    t = rec.t_s
    assert t[0] == 0.0 and (t[1:] > t[:-1]).all()
    # flushed every FLUSH_EVERY_S (1 s) of simulated time: at most that plus one frame is lost
    frame_dt = t[1] - t[0]
    assert t_killed - FLUSH_EVERY_S - frame_dt <= t[-1] <= t_killed and t[-1] > 1.0
    frames = list(rec.frames())
    assert len(frames) == len(t) and frames[-1].cable_xyz.shape == (2, 21, 3)


def test_sigkill_of_gallop_run_from_outside(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    cmd = [*GALLOP, "run", "thesis-8m", "--t-end", "500", "--mcap", str(path), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_for_size(path, 150_000, proc)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    rec = open_recording(path)
    assert rec.truncated and len(rec.scalars) > 10
    assert main(["info", str(path)]) == 1  # truncated: a script is told
    assert "truncated: the writer never closed the file" in capsys.readouterr().out


def test_sigterm_closes_the_recording_properly(tmp_path):
    path = tmp_path / "term.mcap"
    cmd = [*GALLOP, "run", "thesis-8m", "--t-end", "500", "--mcap", str(path), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_size(path, 150_000, proc)
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    rec = open_recording(path)
    assert not rec.truncated  # footer and index written
    assert rec.status == "interrupted"
    assert 0 < rec.t_s[-1] < 500
    assert len(list(rec.frames())) == len(rec.scalars)
    assert os.path.getsize(path) > 150_000
