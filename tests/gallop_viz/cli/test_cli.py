"""`gallop run` and `gallop scenarios` as a user calls them."""

import csv
import io
import subprocess
import sys
import time

import numpy as np
import pytest

from gallop_viz.cli.main import COMMANDS, build_parser, main
from gallop_viz.cli.progress import CompileNotice, Progress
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


def test_every_command_is_listed_with_its_own_help():
    """`gallop --help` lists the commands from COMMANDS without importing them: the same text as when
    each command's module registers its parser."""
    listing = build_parser(None).format_help()
    for name in ["run", *COMMANDS]:
        assert build_parser(name).format_help() == listing, name
    assert all(name in listing for name in COMMANDS)


#: What a help text or a listing must not load.
HEAVY = ("numba", "scipy", "rerun", "viser", "dask", "distributed", "matplotlib", "mcap", "foxglove", "pyarrow", "tqdm")


@pytest.mark.parametrize("argv", [["--help"], ["scenarios"], ["compare", "--help"], ["sweep", "--help"]])
def test_help_and_scenarios_import_nothing_heavy(argv):
    """In a fresh process: no numerics (numba, scipy's solvers), viewer or recording library is loaded by
    these commands."""
    code = (
        "import sys; from gallop_viz.cli.main import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
        "print(' '.join(sorted(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = out.split("\n")[-2].split()
    heavy = [m for m in loaded if any(m == h or m.startswith(h + ".") for h in HEAVY)]
    assert not heavy, heavy


def test_compile_notice_speaks_only_when_the_first_batch_is_slow():
    slow, fast = io.StringIO(), io.StringIO()
    n = CompileNotice(after_s=0.05, stream=slow)
    time.sleep(0.3)
    n.done()
    n.done()  # once only
    lines = slow.getvalue().splitlines()
    assert len(lines) == 2 and "compiling the numerical kernels" in lines[0] and "kernels ready after" in lines[1]
    n = CompileNotice(after_s=0.5, stream=fast)
    n.done()
    time.sleep(0.6)
    assert fast.getvalue() == ""


def test_progress_bar_starts_at_the_first_batch():
    p = Progress(100, enabled=True)
    assert p.bar is None  # nothing while numba compiles: no rate, no ETA from the compile
    p.update(40, 1.0, 1000.0)
    assert p.bar is not None and p.bar.n == 40 and p.bar.total == 100
    p.update(100, 2.0, 1000.0)
    assert p.bar.n == 100
    p.close()
    off = Progress(100, enabled=False)
    off.update(50, 1.0, 1.0)
    assert off.bar is None
