"""`gallop run --viewer viser` end to end in a subprocess: serves on loopback, stays up after the
run, Ctrl-C ends it cleanly with the .viser recording written and the port released."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from gallop_viz.cli.live import free_port
from solver import Simulation, load_scenario
from tests.gallop_viz.viser.test_viser_sink import decode_viser_file

GALLOP = str(Path(sys.executable).with_name("gallop"))


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [GALLOP, "run", *args, "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def read_until(p: subprocess.Popen, words: str, timeout_s: float = 60) -> str:
    lines = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        lines.append(line)
        if words in line or not line:
            break
    return "".join(lines)


def listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def stop(p: subprocess.Popen, sig=signal.SIGINT) -> tuple[str, str]:
    p.send_signal(sig)
    try:
        return p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_viser_run_stays_up_then_ctrl_c_exits_cleanly(tmp_path):
    port, rec = free_port(), tmp_path / "run.viser"
    p = start(
        "thesis-asym",
        "--t-end",
        "1",
        "--viewer",
        "viser",
        "--port",
        str(port),
        "--speed",
        "max",
        "--viser-record",
        str(rec),
    )
    try:
        text = read_until(p, "stays up")
        assert "stays up" in text, text
        assert f"http://127.0.0.1:{port}/" in text
        assert "tension      static" in text  # the summary is printed before the wait
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200
        assert rec.stat().st_size > 0  # written at the end of the run, not at exit
        psutil = pytest.importorskip("psutil")
        conns = [c for c in psutil.Process(p.pid).net_connections(kind="inet") if c.status == "LISTEN"]
        assert conns and all(c.laddr.ip == "127.0.0.1" for c in conns)
    finally:
        out, err = stop(p)
    assert p.returncode in (0, 130), err
    assert "Traceback" not in err
    time.sleep(0.3)
    assert not listening(port)
    n_frames = len(list(Simulation(load_scenario("thesis-asym").with_overrides(t_end_s=1.0)).frames()))
    meta, _ = decode_viser_file(rec.read_bytes())
    updates = [
        m for _, m in meta["messages"] if m.get("name") == "/line/cable/span_02" and "points" in m.get("updates", {})
    ]
    assert len(updates) == n_frames


def test_ctrl_c_during_a_real_time_run_ends_at_once(tmp_path):
    port, rec = free_port(), tmp_path / "cut.viser"
    p = start("thesis-8m", "--viewer", "viser", "--port", str(port), "--viser-record", str(rec))
    try:
        text = read_until(p, "viewer       viser")
        assert "at real time" in text, text
        time.sleep(2.0)
    finally:
        out, err = stop(p, signal.SIGTERM)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert "stays up" not in out  # an interrupted run does not wait
    meta, _ = decode_viser_file(rec.read_bytes())  # the recording of what ran is complete
    assert 0.5 < meta["durationSeconds"] < 10.0
    time.sleep(0.3)
    assert not listening(port)


def test_close_when_done_does_not_wait(tmp_path):
    port = free_port()
    r = subprocess.run(
        [
            GALLOP,
            "run",
            "thesis-8m",
            "--t-end",
            "0.5",
            "--viewer",
            "viser",
            "--port",
            str(port),
            "--speed",
            "max",
            "--close-when-done",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert "stays up" not in r.stdout


def test_busy_port_is_an_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run(
            [GALLOP, "run", "thesis-8m", "--viewer", "viser", "--port", str(port)],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert r.returncode == 2
    assert r.stderr == f"gallop: error: --port {port}: the port is in use on 127.0.0.1 (viser); choose another\n"
