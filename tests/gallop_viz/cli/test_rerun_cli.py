"""`gallop run --rrd / --viewer rerun` end to end, in subprocesses (no display: the web viewer)."""

from __future__ import annotations

import csv
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from tests.gallop_viz.rerun.test_rerun_sink import read_columns

GALLOP = str(Path(sys.executable).with_name("gallop"))


def headless_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return env


def gallop(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [GALLOP, "run", *args, "--no-progress"], capture_output=True, text=True, timeout=timeout, env=headless_env()
    )


def test_rrd_and_csv_hold_the_same_frames(tmp_path):
    rrd, table = tmp_path / "out.rrd", tmp_path / "out.csv"
    r = gallop("thesis-8m", "--t-end", "3", "--rrd", str(rrd), "--csv", str(table))
    assert r.returncode == 0, r.stderr
    with open(table) as fh:
        rows = list(csv.DictReader(fh))
    assert f"rrd          {rrd} ({len(rows)} frames, " in r.stdout  # announced once the file is complete
    cols = read_columns(rrd)
    tension = cols["/tension/horizontal"]
    assert tension["step"] == [int(row["step"]) for row in rows]
    got = np.array([v[0] for v in tension["Scalars:scalars"]])
    assert np.allclose(got, [float(row["tension_N"]) for row in rows], rtol=1e-8, atol=0)  # CSV keeps 9 digits
    z_min = [
        min(min(p[2] for p in strip[0]) for strip in (c1, c2))
        for c1, c2 in zip(
            cols["/world/span_01/cable"]["LineStrips3D:strips"],
            cols["/world/span_02/cable"]["LineStrips3D:strips"],
            strict=True,
        )
    ]
    assert np.allclose(z_min, [float(row["z_min_m"]) for row in rows], atol=1e-4)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--rrd", "/no/such/folder/x.rrd"], "folder /no/such/folder does not exist"),
        (["--rrd", "/proc/x.rrd"], "--rrd /proc/x.rrd: Failed to create file"),
        (["--speed", "0"], "--speed must be a number > 0"),
        (["--speed", "fast"], "--speed must be a number > 0"),
        (["--rerun-every", "0"], "--rerun-every must be an integer >= 1"),
        (["--port", "9999"], "--port needs --viewer"),
        (["--viewer", "viser", "--port", "70000"], "--port must be between 1 and 65535"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, args, words):
    r = gallop("thesis-8m", "--t-end", "0.5", *args)
    assert r.returncode == 2
    assert r.stderr.startswith("gallop: error: ") and words in r.stderr
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1


def test_rrd_dir_is_an_error(tmp_path):
    r = gallop("thesis-8m", "--rrd", str(tmp_path))
    assert r.returncode == 2 and "is a directory" in r.stderr


def test_sigterm_during_a_paced_run_leaves_a_readable_rrd(tmp_path):
    """--speed paces a file-only run; stopping it keeps a finished file with the frames so far."""
    rrd = tmp_path / "paced.rrd"
    p = subprocess.Popen(
        [GALLOP, "run", "thesis-8m", "--rrd", str(rrd), "--speed", "4", "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=headless_env(),
    )
    time.sleep(4.0)  # ~3 s of the run at 4x = ~12 s of the 24.6 s simulated (the run takes ~7 s)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    steps = read_columns(rrd)["/tension/horizontal"]["step"]
    assert 10 < len(steps) < 1001
    assert steps == list(range(0, 10 * len(steps), 10))  # in order, none lost before the stop


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_headless_rerun_serves_the_web_viewer_on_loopback_and_exits_on_ctrl_c(tmp_path):
    from gallop_viz.cli.live import free_port

    web = free_port()
    rrd = tmp_path / "live.rrd"
    p = subprocess.Popen(
        [GALLOP, "run", "thesis-8m", "--t-end", "2", "--viewer", "rerun", "--port", str(web), "--speed", "max"]
        + ["--rrd", str(rrd), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=headless_env(),
    )
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = p.stdout.readline()
            lines.append(line)
            if "stays up" in line or not line:
                break
        text = "".join(lines)
        assert "stays up" in text, text + p.stderr.read()
        url = next(w for w in text.split() if w.startswith(f"http://127.0.0.1:{web}/?url="))
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
        grpc_port = int(url.split("%3A")[-1].split("%2F")[0])
        assert _listening(grpc_port)
        # the run is over and the file finalised while the viewer is still up
        from solver import Simulation, load_scenario

        n_steps = Simulation(load_scenario("thesis-8m").with_overrides(t_end_s=2.0)).n_steps
        assert read_columns(rrd)["/tension/horizontal"]["step"][-1] == n_steps
        p.send_signal(signal.SIGINT)
        p.wait(20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode in (0, 130)
    time.sleep(0.5)
    assert not _listening(web) and not _listening(grpc_port)


def test_with_a_display_the_run_streams_to_the_viewer_s_grpc_server_on_the_port(tmp_path):
    """Where there is a display, `--viewer rerun` logs to the native viewer's gRPC server on
    127.0.0.1:--port (one already listening is reused; here `rerun --serve-grpc` saving what it gets),
    the same frames as the run's --rrd file."""
    from gallop_viz.cli.live import RERUN_BIN, free_port

    port, got, saved = free_port(), tmp_path / "server.rrd", tmp_path / "run.rrd"
    server = subprocess.Popen(
        [str(RERUN_BIN), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port), "--save", str(got)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 30
        while not _listening(port) and time.monotonic() < deadline:
            time.sleep(0.2)
        args = ["thesis-8m", "--t-end", "1", "--viewer", "rerun", "--port", str(port), "--rrd", str(saved)]
        r = subprocess.run(
            [GALLOP, "run", *args, "--speed", "max", "--close-when-done", "--no-progress"],
            capture_output=True,
            text=True,
            timeout=60,
            env={**headless_env(), "DISPLAY": ":99"},
        )
        assert r.returncode == 0, r.stderr
        assert f"native Rerun viewer on port {port}" in r.stdout
        time.sleep(1.0)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(20)
    want = read_columns(saved)["/tension/horizontal"]  # the same stream's file sink
    assert read_columns(got)["/tension/horizontal"] == want and len(want["step"]) > 40


def test_sigkill_of_gallop_leaves_the_frames_logged_so_far_readable(tmp_path):
    """A killed `gallop` cannot close its .rrd: the file has no footer, yet Rerun's reader still
    gives every frame flushed before the kill, in order."""
    rrd = tmp_path / "killed.rrd"
    p = subprocess.Popen(
        [GALLOP, "run", "thesis-8m", "--rrd", str(rrd), "--speed", "4", "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=headless_env(),
    )
    time.sleep(4.0)
    p.kill()
    p.wait(10)
    steps = read_columns(rrd)["/tension/horizontal"]["step"]
    assert 10 < len(steps) < 1001
    assert steps == list(range(0, 10 * len(steps), 10))


def test_the_entry_point_and_the_live_options_import_no_viewer_library():
    """`gallop run --help` builds its parser from cli.live: neither it nor the entry point imports
    rerun (or numba, scipy) by itself."""
    code = (
        "import sys; import gallop_viz.cli.launch, gallop_viz.cli.live; "
        "print(sorted(m for m in ('rerun', 'pyarrow', 'viser') if m in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stderr
