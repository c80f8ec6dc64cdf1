"""Sweep executors: the local process pool and a Dask LocalCluster give the in-process rows; an
interrupted or killed sweep resumes without re-running finished cases."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

import gallop_viz.sweep.run as sweep_mod
from gallop_viz.cli.main import main
from gallop_viz.sweep.run import read_rows, run_sweep
from gallop_viz.sweep.spec import load_spec

SPEC = """base = "thesis-8m"
output = "{out}"
[overrides]
"numerics.cells_per_span" = 20
"run.t_end_s" = {t_end}
"run.every_steps" = 10
[grid]
"line.sag_m" = {{ linspace = [7.0, 11.0, {n}] }}
"numerics.dt_star" = [1e-3, 0.5]
"""
#: What must agree between executors (wall times differ, of course).
SAME = ("status", "error", "peak_tension_N", "min_tension_N", "max_amplitude_m", "slack_time_s", "energy_balance_J")


def spec_file(tmp_path, name: str, n: int = 3, t_end: float = 1.0):
    p = tmp_path / f"{name}.toml"
    p.write_text(SPEC.format(out=tmp_path / name, n=n, t_end=t_end))
    return p


def results(res) -> list[tuple]:
    return [tuple(res.rows[c.case_id].get(k) for k in SAME) for c in res.cases]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    return results(run_sweep(load_spec(spec_file(tmp, "serial")), workers=1, plot=False))


def test_process_pool_gives_the_serial_rows(tmp_path, serial):
    res = run_sweep(load_spec(spec_file(tmp_path, "pool")), workers=2, plot=False)
    assert res.ran == 6 and not res.lost
    assert results(res) == serial
    assert [s[0] for s in serial] == ["ok", "error"] * 3


def test_dask_local_cluster_gives_the_serial_rows(tmp_path, serial, capsys):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        res = run_sweep(load_spec(spec_file(tmp_path, "dask")), scheduler=address, plot=False)
        assert res.ran == 6 and not res.lost and results(res) == serial
        # the command line, with the scheduler in the spec, on a fresh folder; then a resume
        p = spec_file(tmp_path, "dask-cli")
        p.write_text(f'scheduler = "{address}"\n' + p.read_text())
        assert main(["sweep", str(p), "--no-progress", "--no-plot"]) == 1  # 3 of 6 cases fail (dt_star 0.5)
        assert main(["sweep", str(p), "--no-progress", "--no-plot"]) == 1
        out = capsys.readouterr().out
        assert f"Dask cluster {address}" in out and "0 ran, 6 already done" in out
    assert results(run_sweep(load_spec(p), workers=1, plot=False)) == serial


def test_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep_mod, "CONNECT_TIMEOUT_S", 0.5)
    code = main(["sweep", str(spec_file(tmp_path, "nowhere")), "--scheduler", "tcp://127.0.0.1:9", "--no-plot"])
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("gallop: error: cannot reach the Dask scheduler tcp://127.0.0.1:9")
    assert err.count("\n") == 1


@pytest.mark.slow
@pytest.mark.parametrize("how, workers", [(signal.SIGINT, "1"), (signal.SIGKILL, "2")])
def test_interrupted_sweep_resumes(tmp_path, how, workers):
    """Stop a running `gallop sweep` (Ctrl-C, or kill -9 of the main process with a pool running)
    once a few cases are done; running it again runs exactly the cases not done."""
    p = spec_file(tmp_path, "long", n=30, t_end=2.0)
    folder = tmp_path / "long"
    cmd = [sys.executable, "-m", "gallop_viz.cli.main", "sweep", str(p), "--no-progress", "--workers", workers]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while len(list((folder / "cases").glob("*.json"))) < 4 and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(proc.pid, how)
    out, err = proc.communicate(timeout=60)
    done = read_rows(folder)
    assert 4 <= len(done) < 60, "the sweep should be stopped in the middle"
    if how == signal.SIGINT:
        assert proc.returncode == 130 and "run the same command again to resume" in err
        assert "not run" in out and (folder / "results.csv").read_text().count("pending") == 60 - len(done)
    else:
        assert proc.returncode == -signal.SIGKILL
    res = run_sweep(load_spec(p), workers=1, plot=False)
    assert res.skipped == len(done) and res.ran == 60 - len(done)
    assert res.n_ok + res.n_error == 60 and res.n_ok == 30
    assert all(read_rows(folder)[k] == row for k, row in done.items())  # finished rows untouched
