"""`gallop sweep` for scripts: exit 1 with the count when cases failed, the count and an estimate before a
start, --yes for a large sweep, and Ctrl-C / SIGTERM: one line, exit 130, the journal kept (resumable)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from gallop_viz.cli import sweep as sweep_cli
from gallop_viz.cli.main import main
from gallop_viz.sweep.run import CASES_DIR, read_rows

COARSE = '[overrides]\n"numerics.cells_per_span" = 20\n"run.t_end_s" = 1.0\n"run.every_steps" = 5\n'


def write_spec(tmp_path, body: str, overrides: str = COARSE):
    p = tmp_path / "spec.toml"
    p.write_text(f'base = "thesis-8m"\noutput = "{tmp_path / "out"}"\n{overrides}{body}')
    return p


def test_every_case_failed_exits_1_with_the_count(tmp_path, capsys):
    p = write_spec(tmp_path, '[grid]\n"initial.min_sag_m" = [-1.0, -2.0]\n')
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith("gallop: error: 2 of 2 cases failed")


def test_some_failed_exit_1_none_failed_exit_0(tmp_path, capsys):
    p = write_spec(tmp_path, '[grid]\n"initial.min_sag_m" = [8.0, -1.0]\n')
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress"]) == 1
    assert "1 of 2 cases failed" in capsys.readouterr().err
    ok = tmp_path / "ok"
    ok.mkdir()
    p = write_spec(ok, '[grid]\n"initial.min_sag_m" = [8.0, 9.0]\n')
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress"]) == 0


def test_the_start_says_how_many_cases_and_how_long(tmp_path, capsys):
    """The estimate: the cases' cell-steps at the budget's rate, over the workers - checked by hand from
    the steps the coarse case really takes (thesis-8m at 20 cells a span, 1 s)."""
    from gallop_viz.cli import budget
    from solver import load_scenario, simulate

    p = write_spec(tmp_path, '[grid]\n"initial.min_sag_m" = [8.0, 9.0, 10.0]\n')
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("sweep        3 cases of thesis-8m over initial.min_sag_m, about ")
    sc = load_scenario("thesis-8m").with_overrides(cells_per_span=20, t_end_s=1.0, every_steps=5)
    rate = budget.RATE.get(sc.numerics.scheme, budget.DEFAULT_RATE)
    by_hand = 3 * sc.n_spans_total * 20 * simulate(sc).n_steps / rate
    assert budget.duration_text(by_hand) in first


def test_a_large_sweep_needs_yes(tmp_path, capsys, monkeypatch):
    """More than CONFIRM_CASES cases: one line with the count, exit 2, nothing run, no folder made."""
    axis = "[" + ", ".join(str(8.0 + 0.001 * k) for k in range(101)) + "]"
    p = write_spec(tmp_path, f'[grid]\n"initial.min_sag_m" = {axis}\n"wind.speed_m_s" = {axis}\n')
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gallop: error: a large sweep (10,201 cases of thesis-8m") and "--yes" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "out").exists()
    monkeypatch.setattr(sweep_cli, "CONFIRM_CASES", 1)
    small = tmp_path / "s"
    small.mkdir()
    p = write_spec(small, '[grid]\n"initial.min_sag_m" = [8.0, 9.0]\n')
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress"]) == 2
    assert main(["sweep", str(p), "--workers", "1", "--no-plot", "--no-progress", "--yes"]) == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_is_one_line_exit_130_and_the_journal_resumes(tmp_path, sig):
    slow = '[overrides]\n"numerics.cells_per_span" = 4000\n"numerics.cfl" = 0.9\n'
    slow += '"run.t_end_s" = 10.0\n"run.every_steps" = 50\n'
    p = write_spec(tmp_path, '[grid]\n"initial.min_sag_m" = [8.0, 8.5, 9.0, 9.5, 10.0, 10.5]\n', overrides=slow)
    cmd = [sys.executable, "-m", "gallop_viz.cli.main", "sweep", str(p), "--workers", "1", "--no-plot"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    journal = tmp_path / "out" / CASES_DIR
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_dir() and any(journal.iterdir()):
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert [ln for ln in err.splitlines() if ln.strip()] == [
        "gallop: interrupted; finished cases are kept, run the same command again to resume"
    ]
    done = read_rows(tmp_path / "out")
    assert 1 <= len(done) < 6
    again = subprocess.run([*cmd, "--no-progress"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{len(done)} already done" in again.stdout
