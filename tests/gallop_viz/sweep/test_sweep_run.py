"""Running sweeps in-process: rows against direct runs, failing cases, resume, tables and the plot."""

from __future__ import annotations

import csv

import numpy as np
import pyarrow.parquet as pq
import pytest

from gallop_viz.cli.main import main
from gallop_viz.sweep.run import read_rows, run_sweep
from gallop_viz.sweep.spec import load_spec
from solver import Simulation, load_scenario

#: Coarse numerics for every test case: 20 cells per span, 2 s simulated.
COARSE = '[overrides]\n"numerics.cells_per_span" = 20\n"run.t_end_s" = 2.0\n"run.every_steps" = 5\n'


def write_spec(tmp_path, body: str, base: str = "thesis-8m", name: str = "spec.toml"):
    p = tmp_path / name
    p.write_text(f'base = "{base}"\noutput = "{tmp_path / "out"}"\n{COARSE}{body}')
    return p


def direct(name: str, **kw):
    """A direct run of a shipped scenario with the same coarse numerics: (sim, frames)."""
    sc = load_scenario(name).with_overrides(cells_per_span=20, t_end_s=2.0, every_steps=5, **kw)
    sim = Simulation(sc)
    return sim, list(sim.frames())


def test_rows_match_direct_runs_and_bad_cases_are_recorded(tmp_path):
    p = write_spec(tmp_path, '[grid]\n"initial.min_sag_m" = [8.0, 15.0, -1.0]\n"numerics.dt_star" = [1e-3, 0.5]\n')
    res = run_sweep(load_spec(p), workers=1)
    rows = [res.rows[c.case_id] for c in res.cases]
    assert len(rows) == 6 and res.ran == 6 and not res.lost and not res.interrupted
    status = [
        (c.values["initial.min_sag_m"], c.values["numerics.dt_star"], r["status"])
        for c, r in zip(res.cases, rows, strict=True)
    ]
    assert status == [
        (8.0, 1e-3, "ok"),
        (8.0, 0.5, "error"),
        (15.0, 1e-3, "ok"),
        (15.0, 0.5, "error"),
        (-1.0, 1e-3, "error"),
        (-1.0, 0.5, "error"),
    ]
    assert "stability limit" in rows[1]["error"]  # raised when the run is built
    assert "min_sag_m must be >= 0" in rows[4]["error"]  # raised by parse_scenario
    for sag, row in ((8.0, rows[0]), (15.0, rows[2])):
        sim, frames = direct("thesis-8m", dt_star=1e-3) if sag == 8.0 else direct("thesis-15m")
        T_ref = sim.statics.T_ref
        assert row["peak_tension_N"] == pytest.approx(sim.stats.tension_max_star * T_ref, rel=1e-12)
        assert row["min_tension_N"] == pytest.approx(max(sim.stats.tension_min_star, 0.0) * T_ref, rel=1e-12, abs=1e-9)
        z = np.array([f.cable_xyz[..., 2] for f in frames])  # (T, N, P): the 2-D run moves in z only
        assert row["max_amplitude_m"] == pytest.approx(float((z.max(axis=0) - z.min(axis=0)).max()), rel=1e-9)
        assert row["energy_balance_J"] == pytest.approx(frames[-1].energy_J - frames[0].energy_J, rel=1e-9)
        assert row["slack_time_s"] == pytest.approx(sim.statics.seconds(sim.stats.slack_time_star), abs=1e-12)
        assert row["n_steps"] == sim.n_steps and row["cells_per_span"] == 20 and row["frames"] == len(frames)
        assert row["peak_tension_N"] >= row["static_tension_N"] >= row["min_tension_N"]
        assert 0.0 < row["solver_s"] <= row["wall_s"]
    assert rows[2]["slack_time_s"] > 0.0 and rows[0]["slack_time_s"] == 0.0  # released from 15 m it goes slack


def test_an_unexpected_exception_fails_only_its_case(tmp_path, monkeypatch):
    import solver  # run_case takes simulate from it when it runs

    real = solver.simulate

    def flaky(scenario):
        if scenario.line.sag == 7.0:
            raise ZeroDivisionError("boom")
        return real(scenario)

    monkeypatch.setattr(solver, "simulate", flaky)
    res = run_sweep(load_spec(write_spec(tmp_path, '[grid]\n"line.sag_m" = [9.0, 7.0, 8.0]\n')), workers=1)
    rows = [res.rows[c.case_id] for c in res.cases]
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert rows[1]["error"] == "ZeroDivisionError: boom"


def test_resume_skips_finished_cases(tmp_path):
    p = write_spec(tmp_path, '[grid]\n"line.sag_m" = [8.0, 9.0, 10.0]\n"numerics.dt_star" = [1e-3, 5.0]\n')
    first = run_sweep(load_spec(p), workers=1, plot=False)
    assert first.ran == 6 and first.n_ok == 3 and first.n_error == 3
    files = sorted((tmp_path / "out" / "cases").glob("*.json"))
    assert len(files) == 6
    stamps = {f.name: f.stat().st_mtime_ns for f in files}
    again = run_sweep(load_spec(p), workers=1, plot=False)
    assert again.ran == 0 and again.skipped == 6
    files[0].unlink()  # as if that case had not finished
    third = run_sweep(load_spec(p), workers=1, plot=False)
    assert third.ran == 1 and third.skipped == 5
    assert all(f.stat().st_mtime_ns == stamps[f.name] for f in files[1:])
    retry = run_sweep(load_spec(p), workers=1, plot=False, retry_errors=True)
    assert retry.ran == 3 and retry.n_error == 3  # the failed ones run again (and fail again)
    # a changed override changes every case's inputs: nothing is reused
    p.write_text(p.read_text().replace('"run.t_end_s" = 2.0', '"run.t_end_s" = 1.0'))
    changed = run_sweep(load_spec(p), workers=1, plot=False)
    assert changed.ran == 6 and len(read_rows(tmp_path / "out")) == 12


def test_tables_round_trip_and_summary_png(tmp_path, capsys):
    p = write_spec(
        tmp_path,
        '[grid]\n"wind.speed_m_s" = [4.0, 12.0, -3.0]\n"damping.ratio" = [0.0, 0.02]\n',
        base="gallop-thesis-10ms",
    )
    assert main(["sweep", str(p), "--no-progress"]) == 1  # 2 of the 6 cases fail (a negative wind): a script is told
    out = capsys.readouterr().out
    assert "4 ok, 2 failed, 0 not run" in out and "wind.speed_m_s must be >= 0" in out
    folder = tmp_path / "out"
    table = pq.read_table(folder / "results.parquet").to_pylist()
    with open(folder / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(table) == len(rows) == 6
    assert list(rows[0])[:4] == ["case", "case_id", "wind.speed_m_s", "damping.ratio"]
    for t, c in zip(table, rows, strict=True):
        assert t["case_id"] == c["case_id"] and t["status"] == c["status"]
        assert float(c["wind.speed_m_s"]) == t["wind.speed_m_s"]
        if t["status"] == "ok":
            assert float(c["peak_tension_N"]) == pytest.approx(t["peak_tension_N"], rel=1e-12)
            assert t["horizontal_amplitude_m"] > 0.0  # the wind moves the line out of its plane
        else:
            assert t["peak_tension_N"] is None and c["peak_tension_N"] == "" and t["error"]
    png = (folder / "summary.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
