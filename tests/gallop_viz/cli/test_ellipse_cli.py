"""`gallop ellipse` as a user calls it: the printed axes against the methods' formulas and the sources'
worked examples, and one-line errors with exit status 2."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import pytest

from gallop_viz.cli.main import main

FT = 0.3048


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        status = main(["ellipse", *argv])
    except SystemExit as exc:  # argparse's errors
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


def lengths(out: str) -> dict[str, tuple[float, float]]:
    """'major axis   3.315 m (10.88 ft)' -> {'major axis': (3.315, 10.88)}."""
    found = re.findall(r"^(major axis|minor axis|lower end)\s+([\d.]+) m \(([\d.]+) ft\)", out, re.M)
    return {name: (float(m), float(ft)) for name, m, ft in found}


def test_rea_prints_the_worked_example(capsys):
    """D = 7.9 ft, swing 9.5 deg: 10.9 x 4.3 ft, lower end 2 ft below rest, tilt 4.75 deg; at mid-span."""
    status, out, err = run(capsys, "--method", "rea", "--sag-m", f"{7.9 * FT}", "--swing-deg", "9.5", "--span-m", "300")
    assert status == 0 and err == ""
    got = lengths(out)
    sag = 7.9 * FT
    assert got["major axis"][0] == pytest.approx(1.25 * sag + FT, abs=5e-4)
    assert got["minor axis"][0] == pytest.approx(0.4 * (1.25 * sag + FT), abs=5e-4)
    assert got["lower end"][0] == pytest.approx(0.25 * sag, abs=5e-4)
    assert abs(got["major axis"][1] - 10.9) <= 0.05 and abs(got["minor axis"][1] - 4.3) <= 0.05
    assert round(got["lower end"][1]) == 2
    for name, (m, ft) in got.items():  # the feet in brackets are the metres converted
        assert ft == pytest.approx(m / FT, abs=0.01), name
    assert "4.75 deg from vertical" in out and "mid-span, 150.0 m from a tower" in out


def test_toye_and_cigre_print_the_worked_examples(capsys):
    status, out, _ = run(capsys, "--method", "toye", "--span-m", f"{1000 * FT}", "--sag-m", f"{24.99 * FT}")
    got = lengths(out)
    assert status == 0 and abs(got["major axis"][1] - 9.8) <= 0.05 and abs(got["minor axis"][1] - 5.9) <= 0.05
    assert "quarter span" in out and f"{0.25 * 1000 * FT:.1f} m from a tower" in out
    status, out, _ = run(capsys, "--method", "cigre", "--sag-m", f"{5.72 * FT}", "--diameter-m", "0.02814")
    assert status == 0 and abs(lengths(out)["major axis"][1] - 16.9) <= 0.05
    status, out, _ = run(capsys, "--method", "cigre", "--sag-m", f"{20.65 * FT}", "--diameter-m", "0.02814", "--bundle")
    got = lengths(out)
    assert status == 0 and abs(got["major axis"][1] - 20.0) <= 0.05 and "bundle" in out
    amplitude = 170 * 0.02814 * math.log(8 * 20.65 * FT / (500 * 0.02814))
    assert got["minor axis"][0] == pytest.approx(0.4 * amplitude, abs=5e-4)
    assert got["lower end"][0] == pytest.approx(0.3 * amplitude, abs=5e-4)


def test_inputs_a_method_does_not_take_are_named(capsys):
    status, out, _ = run(capsys, "--method", "cigre", "--sag-m", "6", "--diameter-m", "0.03", "--swing-deg", "10")
    assert status == 0 and "not used     --swing-deg" in out and "no tilt" in out
    status, out, _ = run(capsys, "--method", "rea", "--sag-m", "6")
    assert status == 0 and "not used" not in out


@pytest.mark.parametrize(
    "argv, names",
    [
        (["--method", "toye", "--sag-m", "3"], "--span-m"),
        (["--method", "cigre", "--sag-m", "3"], "--diameter-m"),
        (["--method", "rea", "--sag-m", "-3"], "--sag-m"),
        (["--method", "rea", "--sag-m", "nan"], "--sag-m"),
        (["--method", "rea", "--sag-m", "3", "--swing-deg", "90"], "--swing-deg"),
        (["--method", "rea", "--sag-m", "3", "--swing-deg", "-5"], "--swing-deg"),
        (["--method", "toye", "--span-m", "0", "--sag-m", "3"], "--span-m"),
        (["--method", "toye", "--span-m", "8", "--sag-m", "300"], "sag_m"),
        (["--method", "cigre", "--sag-m", "0.1", "--diameter-m", "0.03"], "sag_m"),
        (["--method", "cigre", "--sag-m", "1", "--diameter-m", "0.03", "--bundle"], "sag_m"),
        (["--method", "davison", "--sag-m", "3"], "--method"),
        (["--sag-m", "3"], "--method"),
        (["--method", "rea"], "--sag-m"),
    ],
)
def test_bad_options_one_line_and_status_2(capsys, argv, names):
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert err.startswith("gallop: error: ") and err.count("\n") == 1 and names in err


def test_the_installed_command():
    """In a fresh process, as typed: prints the ellipse and exits 0; refuses a bad swing with status 2."""
    argv = [sys.executable, "-m", "gallop_viz.cli.main", "ellipse", "--method", "rea", "--sag-m", "6"]
    done = subprocess.run(argv, capture_output=True, text=True)
    assert done.returncode == 0 and "major axis   7.805 m (25.61 ft)" in done.stdout  # 1.25 x 6 + 0.3048
    done = subprocess.run([*argv, "--swing-deg", "inf"], capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.startswith("gallop: error: ") and done.stdout == ""


def test_help_loads_nothing_heavy():
    code = (
        "import sys; from gallop_viz.cli.main import main\n"
        "try:\n    main(['ellipse', '--help'])\nexcept SystemExit:\n    pass\n"
        "print(' '.join(sorted(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = out.split("\n")[-2].split()
    heavy = ("numba", "scipy", "rerun", "viser", "matplotlib", "foxglove", "pyarrow")
    assert not [m for m in loaded if m.split(".")[0] in heavy]
