"""Every kind of bad input gets a one-line error naming the problem and a non-zero exit code."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from gallop_viz.cli.main import main
from solver import InputError, LineParams
from solver.errors import StabilityError

GOOD = """
name = "mine"
[line]
span_m = 300.0
sag_m = 8.0
n_spans = 3
[initial]
factor = 0.9
[numerics]
cells_per_span = 50
cfl = 0.5
[run]
t_end_s = 0.5
"""


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, err, *words):
    assert code != 0
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("gallop: error: ")
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"m": 0.0}, "m must"),
        ({"EA": -1.0}, "EA must"),
        ({"span": math.inf}, "span must"),
        ({"sag": math.nan}, "sag must"),
        ({"g": "x"}, "g must"),
        ({"n_spans": 0}, "n_spans must be an integer >= 1"),
        ({"n_spans": 1.5}, "n_spans"),
        ({"string_length": 0.0}, "string_length"),
        ({"sag": 100.0, "span": 320.0}, "sag must be below"),
    ],
)
def test_line_parameters_are_validated(kwargs, word):
    with pytest.raises(InputError, match=word):
        LineParams(**kwargs)


def test_stretch_outside_model():
    # a soft cable: the static elastic stretch would double the length
    with pytest.raises(InputError, match="unstretched length"):
        LineParams(EA=1e3, m=10.0)
        from solver import solve_statics

        solve_statics(LineParams(EA=1e3, m=10.0))


def write(tmp_path: Path, text: str, name="case.toml") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_good_user_file_runs(tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", write(tmp_path, GOOD), "--no-progress")
    assert code == 0, err
    assert "scenario     mine" in out


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("sag_m = 8.0", "sag_m = -8.0", ["sag must be a finite number > 0"]),
        ("n_spans = 3", "n_spans = 0", ["n_spans must be an integer >= 1"]),
        ("sag_m = 8.0", "sag_m = 90.0", ["sag must be below"]),
        ("span_m = 300.0", "span_m = 300.0\nspan = 2", ["unknown key 'span' in [line]"]),
        ("factor = 0.9", "factor = 0.9\nmin_sag_m = 3.0", ["[initial] needs exactly one"]),
        ("cells_per_span = 50", "cells_per_span = 2", ["cells_per_span must be an integer >= 4"]),
        ("cfl = 0.5", "cfl = 0.5\ndt_s = 0.01", ["only one of dt_s, dt_star, cfl"]),
        ("cfl = 0.5", "cfl = 1.5", ["cfl must be <= 1"]),
        ("cells_per_span = 50", 'cells_per_span = 50\nscheme = "magic"', ["scheme must be one of", "magic"]),
        ("t_end_s = 0.5", "t_end_s = 0", ["run.t_end_s must be a finite number > 0"]),
        ("t_end_s = 0.5", "", ["[run] needs one of t_end_s, t_end_star"]),
        ('name = "mine"', 'name = "mine"\n[[[', ["is not valid TOML"]),
    ],
)
def test_malformed_scenarios(tmp_path, capsys, old, new, words):
    text = GOOD.replace(old, new)
    assert text != GOOD
    code, _, err = run_cli(capsys, "run", write(tmp_path, text), "--no-progress")
    assert code == 2
    assert_one_line_error(code, err, *words)


def test_bad_profile(tmp_path, capsys):
    text = GOOD.replace("factor = 0.9", "profile_x_m = [0.0, 150.0, 300.0]\nprofile_z_m = [0.0, -8.0, -1.0]")
    code, _, err = run_cli(capsys, "run", write(tmp_path, text), "--no-progress")
    assert_one_line_error(code, err, "must start and end at 0 m")
    text = GOOD.replace("factor = 0.9", "profile_x_m = [0.0, 150.0]\nprofile_z_m = [0.0, -8.0, 0.0]")
    code, _, err = run_cli(capsys, "run", write(tmp_path, text), "--no-progress")
    assert_one_line_error(code, err, "equal length")


def test_unknown_scenario_and_missing_file(capsys):
    code, _, err = run_cli(capsys, "run", "thesis-99m")
    assert_one_line_error(code, err, "unknown scenario 'thesis-99m'", "thesis-8m")
    code, _, err = run_cli(capsys, "run", "/nonexistent/case.toml")
    assert_one_line_error(code, err, "does not exist")


def test_unstable_time_step_is_refused(capsys):
    code, _, err = run_cli(capsys, "run", "thesis-8m", "--dt", "0.05")
    assert code == 2
    assert_one_line_error(code, err, "breaks the upwind stability limit", "use dt <=")


def test_stable_time_step_limit_is_honest():
    # the limit printed is really the edge: just below it runs, just above it is refused
    from solver import Simulation, load_scenario

    sc = load_scenario("thesis-15m")
    with pytest.raises(StabilityError) as exc:
        Simulation(sc.with_overrides(dt_s=0.05))
    limit = float(str(exc.value).split("use dt <= ")[1].split(" s")[0])
    Simulation(sc.with_overrides(dt_s=limit * 0.999))
    with pytest.raises(StabilityError):
        Simulation(sc.with_overrides(dt_s=limit * 1.01))


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "thesis-8m", "--cells-per-span", "3"], ["--cells-per-span must be an integer >= 4"]),
        (["run", "thesis-8m", "--dt", "-1"], ["--dt must be a finite number > 0"]),
        (["run", "thesis-8m", "--t-end", "nan"], ["--t-end must be a finite number > 0"]),
        (["run", "thesis-8m", "--every", "0"], ["--every must be"]),
        (["run", "thesis-8m", "--every", "xs"], ["--every must be"]),
        (["run", "thesis-8m", "--cfl", "0.5", "--dt", "0.001"], ["not allowed with"]),
        (["run", "thesis-8m", "--csv", "/nonexistent/dir/out.csv"], ["does not exist"]),
    ],
)
def test_bad_options(capsys, argv, words):
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    _, err = capsys.readouterr()
    assert_one_line_error(exc.value.code, err.strip().splitlines()[-1] if err else err, *words)


def test_console_script_exit_code(tmp_path):
    # the installed entry point, as a user calls it
    r = subprocess.run(
        [sys.executable, "-m", "gallop_viz.cli.main", "run", "thesis-8m", "--dt", "1"], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
