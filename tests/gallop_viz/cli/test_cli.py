"""`gallop run` and `gallop scenarios` as a user calls them."""

import csv

import numpy as np
import pytest

from gallop_viz.cli.main import main
from solver import load_scenario, shipped_names


def test_scenarios_lists_the_five_thesis_cases(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out.splitlines()
    names = [ln.split()[0] for ln in out]
    thesis = ["thesis-15m", "thesis-6m", "thesis-8m", "thesis-asym", "thesis-steady"]
    assert set(thesis) <= set(names)
    assert names == sorted(shipped_names())
    assert all("Fig 5." in ln for ln in out if ln.split()[0] in thesis)
    for ln in out:  # the listing reads the files' descriptions; they are the parsed scenarios'
        name, description = ln.split(maxsplit=1) if " " in ln.strip() else (ln.strip(), "")
        assert description.strip() == load_scenario(name).description


def test_run_thesis_8m_with_csv(tmp_path, capsys):
    path = tmp_path / "out.csv"
    assert main(["run", "thesis-8m", "--csv", str(path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    for word in ("static 13978.4 N", "peak", "largest swing", "slack        none", "energy       drift", "wall time"):
        assert word in out
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 1001  # every 10 steps of 10,000, plus t = 0
    for col in ("t_s", "t_star", "tension_N", "energy", "slack"):
        assert col in rows[0]
    t = np.array([float(r["t_s"]) for r in rows])
    assert t[0] == 0.0 and t[-1] == pytest.approx(24.575, rel=1e-4)
    T = np.array([float(r["tension_N"]) for r in rows])
    # "minimum at 8 m": the line starts above its static shape at 32 % of the static tension, then falls
    assert T[0] == pytest.approx(0.2624 * 17004.7, rel=1e-3)
    assert T.max() > 13978.4
    # the summary's peak tension is at least the largest logged one (it is tracked at every step)
    peak = float(out.split("peak ")[1].split(" N")[0])
    assert peak >= T.max() - 0.05


def test_run_overrides(tmp_path, capsys):
    path = tmp_path / "o.csv"
    argv = ["run", "thesis-15m", "--cells-per-span", "50", "--cfl", "0.5", "--t-end", "2", "--every", "0.1s"]
    assert main([*argv, "--csv", str(path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "50 cells/span" in out and "slack" in out
    rows = list(csv.DictReader(path.open()))
    t = np.array([float(r["t_s"]) for r in rows])
    assert t[-1] == pytest.approx(2.0, abs=0.05)
    assert np.allclose(np.diff(t)[:-1], 0.1, rtol=0.1)
    assert any(r["slack"] == "1" for r in rows)


def test_help_texts(capsys):
    for argv in (["--help"], ["run", "--help"], ["scenarios", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--cells-per-span" in out and "SI" in out
