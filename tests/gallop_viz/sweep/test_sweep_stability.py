"""The sweep's stability: the max_growth_rate_1_s column of a time sweep and the stability-only sweep (`--stability`),
against Den Hartog's closed form sigma = -rho U d (C_L' + C_D) / (4 m) - zeta 2 pi f (every vertical mode of the
wind test's line has it: c and the aerodynamic damping are the same per length on every mode)."""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import replace

import pytest

from gallop_viz.cli.main import main
from gallop_viz.sweep.run import STABILITY_DIR, read_rows, run_case, run_sweep
from gallop_viz.sweep.spec import load_spec
from solver.model.forcing import Forcing
from solver.model.statics import solve_statics
from solver.scenario import load_scenario

RHO, D, ZETA, FREQ = 1.225, 0.03, 0.005, 0.369


def den_hartog(U: float) -> float:
    return -RHO * U * D * (-3.0 + 1.0) / 4.0 - ZETA * 2 * math.pi * FREQ


def base(tmp_path) -> str:
    aero = tmp_path / "aero.toml"
    aero.write_text('kind = "polynomial"\ncl = [0.0, -3.0]\ncd = [1.0]\n')
    p = tmp_path / "line.toml"
    p.write_text(
        f"[line]\nn_spans = 2\ndiameter_m = {D}\n[initial]\nperturb_z_m = 0.01\nperturb_loops = 2\n"
        '[numerics]\nscheme = "upwind"\ncells_per_span = 16\ncfl = 0.9\n[run]\nt_end_s = 1.0\nevery_steps = 20\n'
        f'[wind]\nspeed_m_s = 8.0\naero = "{aero}"\n[damping]\nratio = {ZETA}\nfrequency_hz = {FREQ}\n'
    )
    return str(p)


def spec(tmp_path, speeds) -> str:
    p = tmp_path / "spec.toml"
    p.write_text(f'base = "{base(tmp_path)}"\noutput = "{tmp_path / "out"}"\n[grid]\n"wind.speed_m_s" = {speeds}\n')
    return str(p)


def test_time_sweep_row_has_the_largest_growth_rate(tmp_path):
    data = tomllib.loads(open(base(tmp_path)).read())
    row = run_case(data, "dh")
    assert row["status"] == "ok", row["error"]
    assert row["max_growth_rate_1_s"] == pytest.approx(den_hartog(8.0), rel=1e-7)


def test_stability_sweep_rows_tables_and_journal(tmp_path):
    speeds = [0.0, 4.0, 12.0]
    res = run_sweep(load_spec(spec(tmp_path, speeds)), workers=1, stability=True)
    assert res.ran == 3 and res.n_ok == 3
    out = tmp_path / "out"
    assert (out / "stability.csv").is_file() and (out / "stability.parquet").is_file()
    assert (out / "stability.png").is_file() and not (out / "results.csv").exists()
    rows = list(csv.DictReader(open(out / "stability.csv")))
    for U, r in zip(speeds, rows, strict=True):
        growth = float(r["max_growth_rate_1_s"])
        if U == 0.0:  # still air: every mode decays at c / (2 m)
            assert growth == pytest.approx(-ZETA * 2 * math.pi * FREQ, rel=1e-9)
            assert r["least_stable_mechanism"] == "" and int(r["unstable_modes"]) == 0
        else:
            assert growth == pytest.approx(den_hartog(U), rel=1e-7)
            assert r["least_stable_mechanism"].startswith("Den Hartog")
            assert int(r["unstable_modes"]) > 0
        sc = load_scenario(base(tmp_path))
        sc = replace(sc, wind=replace(sc.wind, speed_m_s=U))
        st = solve_statics(sc.line)
        assert float(r["static_tension_N"]) == pytest.approx(
            Forcing.build(sc, st).equilibrium_tension() * st.T_ref, rel=1e-12
        )
    assert len(read_rows(out, STABILITY_DIR)) == 3 and not read_rows(out)
    again = run_sweep(load_spec(spec(tmp_path, speeds)), workers=1, stability=True)
    assert again.ran == 0 and again.skipped == 3  # resumed: nothing to do


def test_stability_sweep_in_a_pool_of_two(tmp_path):
    """The chunked pool path: the same rows as the closed form, in the spec's order."""
    speeds = [float(u) for u in range(2, 22)]
    res = run_sweep(load_spec(spec(tmp_path, speeds)), workers=2, stability=True, plot=False)
    assert res.n_ok == 20 and not res.lost
    got = [res.rows[c.case_id]["max_growth_rate_1_s"] for c in res.cases]
    assert got == pytest.approx([den_hartog(U) for U in speeds], rel=1e-7)


def test_cli_stability_sweep_and_bad_flags(tmp_path, capsys):
    p = spec(tmp_path, [4.0, 8.0])
    assert main(["sweep", p, "--stability", "--workers", "1", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "2 stability cases" in out and "stability.csv" in out
    status = main(["sweep", p, "--modes", "4", "--workers", "1"])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith("gallop: error: --modes goes with --stability") and err.count("\n") == 1
