"""`gallop stability` as a user calls it: the printed growth rates against the closed forms of docs/torsion.md
section 6 (Den Hartog, the structural damping alone), the mechanism column, and one-line errors with exit 2."""

from __future__ import annotations

import math
import re

import pytest

from gallop_viz.cli.main import COMMANDS, main

RHO = 1.225


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        status = main(["stability", *argv])
    except SystemExit as exc:  # argparse's errors
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


def scenario(tmp_path, cl, cd, cm=(), U=8.0, torsion="", damping=(0.005, 0.369), d=0.03, extra=""):
    aero = tmp_path / "aero.toml"
    aero.write_text(f'kind = "polynomial"\ncl = {list(cl)}\ncd = {list(cd)}\n' + (f"cm = {list(cm)}\n" if cm else ""))
    wind = f'[wind]\nspeed_m_s = {U}\naero = "{aero}"\n' if U is not None else ""
    damp = f"[damping]\nratio = {damping[0]}\nfrequency_hz = {damping[1]}\n" if damping else ""
    text = f"[line]\nn_spans = 1\ndiameter_m = {d}\n[run]\nt_end_s = 1.0\n{wind}{damp}{torsion}{extra}"
    path = tmp_path / "case.toml"
    path.write_text(text)
    return str(path)


def rows(out: str) -> list[dict]:
    """The mode table's lines as dicts (mode label, frequency, sigma, damping ratio, shares, mechanism)."""
    pat = re.compile(
        r"^(\S+) +(\d+) +(span \d+(?: \(of \d+\))? k=\d+) +([\d.]+) +([+-][\d.]+) +([+-][\d.]+) +"
        r"([\d.]+) +([\d.]+) +([\d.]+|-) *(.*)$",
        re.M,
    )
    return [
        {"mode": m[2], "f": float(m[3]), "sigma": float(m[4]), "zeta": float(m[5]), "y": float(m[6]),
         "z": float(m[7]), "mechanism": m[9]}
        for m in pat.findall(out)
    ]  # fmt: skip


def test_registered():
    assert COMMANDS["stability"][0] == "gallop_viz.cli.stability"


@pytest.mark.parametrize("U", [4.0, 12.0])
def test_den_hartog_growth_rate_printed(tmp_path, capsys, U):
    """The Den Hartog test's scenario (C_L = -3 x, C_D = 1, d = 0.03 m): the two-loop mode's sigma =
    -rho U d (C_L' + C_D) / (4 m) - zeta 2 pi f, the largest of all, named Den Hartog."""
    status, out, err = run(capsys, scenario(tmp_path, [0.0, -3.0], [1.0], U=U))
    assert status == 0 and err == ""
    expected = -RHO * U * 0.03 * (-2.0) / 4.0 - 0.005 * 2 * math.pi * 0.369
    table = rows(out)
    two_loop = next(r for r in table if r["mode"] == "span 1 k=2" and r["z"] > 50)
    assert two_loop["sigma"] == pytest.approx(expected, abs=1e-5)
    assert two_loop["mechanism"].startswith("Den Hartog")
    verdict = out.strip().splitlines()[-2]
    assert verdict.startswith("UNSTABLE: largest growth rate +")
    assert float(verdict.split()[4]) == pytest.approx(expected, rel=1e-3)
    sig = [r["sigma"] for r in table]
    assert sig == sorted(sig, reverse=True)  # the least stable first


def test_without_wind_everything_decays_at_the_structural_rate(tmp_path, capsys):
    status, out, _ = run(capsys, scenario(tmp_path, [0.0], [1.0], U=None, damping=(0.01, 0.3)), "--all")
    assert status == 0
    table = rows(out)
    assert len(table) == 2 * 8  # y and z, 8 sines, one span
    for r in table:
        assert r["sigma"] == pytest.approx(-0.01 * 2 * math.pi * 0.3, abs=1e-5)  # c / (2 m) on every mode
        assert r["mechanism"] == ""
    assert "stable: largest growth rate -0.0188" in out
    assert "no [torsion]" in out


def test_worked_example_twist_column_and_mechanism(tmp_path, capsys):
    """docs/torsion.md section 6's aerodynamics with a twist tuned below the vertical: Den Hartog stable
    (C_L' + C_D = 1.5), the twist-like mode grows by the aerodynamic z-theta coupling."""
    path = scenario(tmp_path, [0.0, 0.5], [1.0], [0.0, -0.05], U=10.0, d=0.05, damping=(0.005, 0.3))
    from solver.model.forcing import Forcing
    from solver.model.statics import solve_statics
    from solver.scenario import load_scenario

    sc = load_scenario(path)
    st = solve_statics(sc.line)
    H = Forcing.build(sc, st).equilibrium_tension() * st.T_ref
    f2 = math.sqrt(H) / st.L  # the two-loop mode [Hz]: 2 pi c / L / (2 pi)
    GJ = 0.01 * (0.25 / 0.30 * f2 * st.L / 2) ** 2  # twist k = 2 at 0.25 / 0.30 of it
    torsion = f"[torsion]\nGJ_N_m2 = {GJ}\ninertia_kg_m = 0.01\ndamping_ratio = 0.005\ncharacteristic_radius_m = 0.0\n"
    status, out, _ = run(capsys, scenario(tmp_path, [0.0, 0.5], [1.0], [0.0, -0.05], U=10.0, d=0.05,
                                          damping=(0.005, 0.3), torsion=torsion))  # fmt: skip
    assert status == 0
    top = rows(out)[0]
    assert top["sigma"] > 0 and top["mechanism"] == "aerodynamic z-theta coupling"
    assert "th %" in out and out.strip().splitlines()[-2].startswith("UNSTABLE")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["/nonexistent/case.toml"], "does not exist"),
        (["thesis-steady", "--modes", "0"], "--modes must be an integer >= 1"),
        (["thesis-steady", "--modes", "x"], "--modes"),
        (["thesis-steady", "--modes", "5000"], "--modes must be at most"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, message):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert err.startswith("gallop: error: ") and err.count("\n") == 1 and message in err


def test_bad_scenario_is_one_line_exit_2(tmp_path, capsys):
    status, _, err = run(capsys, scenario(tmp_path, [0.0], [1.0], extra="[torsion]\nGJ_N_m2 = -1.0\n"))
    assert status == 2 and err.startswith("gallop: error: ") and err.count("\n") == 1
