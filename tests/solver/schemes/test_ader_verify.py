"""`gallop verify ader --fast` prints the study's tables, orders and the thesis's Table 5.8."""

from __future__ import annotations

from gallop_viz.cli.main import main


def test_verify_ader_fast(capsys):
    assert main(["verify", "ader", "--fast"]) == 0
    out = capsys.readouterr().out
    assert "Table 5.8" in out and "L-inf" in out
    # the CFL-0.8 diagonal of m = 3, r = 1: observed orders printed near 3, thesis value beside it
    lines = out.splitlines()
    summary = lines[next(i for i, x in enumerate(lines) if x.startswith("CFL 0.8 diagonal")) :]
    i = next(k for k, x in enumerate(summary) if x.startswith("m=3 r=1"))
    m3 = summary[i + 2]  # ds = 0.05, dt = 0.02
    tokens = m3.replace("m=3 r=1", "").split()
    assert tokens[:2] == ["0.05", "0.02"]
    assert 2.9 <= float(tokens[3]) <= 3.2 and 2.9 <= float(tokens[5]) <= 3.2  # L2 and L-inf orders
    assert "5.229e-04" in m3  # thesis Table 5.8 beside it
    assert "unstable" in out  # m = 3, r = 0 and the entries above CFL 1


def test_verify_needs_a_check(capsys):
    try:
        main(["verify"])
    except SystemExit as exc:
        assert exc.code == 2
    assert "gallop: error:" in capsys.readouterr().err
