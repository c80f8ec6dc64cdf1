"""`gallop verify cable --fast`: the work-precision table and plot are produced; bad input is one line."""

from __future__ import annotations

import argparse

import pytest

from gallop_viz.analysis import verify_cable
from gallop_viz.cli import main as cli
from solver import schemes


def gallop(argv: list[str]) -> int:
    """Run the CLI; until `gallop verify` exists, through a tiny stand-in parser with the same shape."""
    if "gallop_viz.cli.verify" in cli.COMMAND_MODULES:
        return cli.main(argv)
    parser = cli.Parser(prog="gallop")
    verify = parser.add_subparsers(dest="command", parser_class=cli.Parser).add_parser("verify")
    verify_cable.register(verify.add_subparsers(dest="check", parser_class=cli.Parser))
    try:
        args = parser.parse_args(argv)
        return args.func(args)
    except cli.GallopError as exc:
        import sys

        sys.stderr.write(f"gallop: error: {exc}\n")
        return 2


def test_verify_cable_fast_table_and_png(tmp_path, capsys):
    png = tmp_path / "wp.png"
    assert gallop(["verify", "cable", "--fast", "--png", str(png)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for name in schemes.names():  # every registered scheme has its rows, with numbers in them
        rows = [ln for ln in lines if ln.startswith(f"{name} @ ")]
        assert len(rows) == len(verify_cable.FAST.cells) * len(verify_cable.FAST.cfl_fractions), name
        assert all("failed" not in r for r in rows), rows
    thesis = [ln for ln in lines if ln.startswith("upwind (thesis)")]
    assert len(thesis) == 1 and " 1000 " in thesis[0]  # dt* = 1e-3 to t* = 1
    assert "sine-Galerkin" in out and "|T_K - T_2K|" in out and "most accurate" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_verify_cable_study_errors_are_consistent():
    """Run the fast study directly: upwind beats nothing at reference accuracy, modal is the most
    accurate, errors shrink with refinement for the grid schemes."""
    study = verify_cable.run_study("thesis-8m", verify_cable.FAST, scheme_names=["upwind", "modal"])
    by = {(r.scheme, r.cells, r.cfl_fraction): r for r in study.rows}
    coarse, fine = verify_cable.FAST.cells
    for s in ("upwind", "modal"):
        assert by[(s, fine, 0.9)].err_N < by[(s, coarse, 0.9)].err_N
    assert by[("modal", fine, 0.9)].rel_err < 0.01 * by[("upwind", fine, 0.9)].rel_err
    thesis = by[("upwind", 100, None)]
    assert thesis.steps == 1000 and 0.0 < thesis.drift < 0.1  # upwind dissipates energy
    # relative error is the absolute error over the reference's swing
    assert abs(thesis.rel_err * study.swing_star * study.T_ref_N - thesis.err_N) < 1e-6 * thesis.err_N


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--png", "/nonexistent-folder/x.png"], "--png"),
        (["--scenario", "no-such-scenario"], "no-such-scenario"),
        (["--modes", "2"], "--modes"),
    ],
)
def test_verify_cable_bad_input_one_line(argv, words, capsys):
    try:
        rc = gallop(["verify", "cable", "--fast", *argv])
    except SystemExit as exc:  # argparse errors exit through the project's Parser
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("gallop: error:") and words in err and err.count("\n") == 1
    assert "Traceback" not in err


def test_register_adds_cable_parser():
    from gallop_viz.cli import verify

    parser = argparse.ArgumentParser()
    verify.register(parser.add_subparsers())
    args = parser.parse_args(["verify", "cable", "--fast", "--scenario", "thesis-6m"])
    assert args.fast and args.scenario == "thesis-6m" and args.func is verify_cable.cmd_verify_cable
