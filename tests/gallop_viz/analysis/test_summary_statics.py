"""The summary says when the reduced model's statics are more than 1 % from the elastic catenary (issue 19:
a 40 m sag on 320 m spans is +6.0 % and ran without a word), and says nothing on the thesis line (+0.3 %)."""

from gallop_viz.cli.main import main
from tests.solver.scenario.test_bad_input import write

CASE = """
name = "deep"
[line]
sag_m = {sag}
[initial]
factor = 0.9
[numerics]
cells_per_span = 20
cfl = 0.5
[run]
t_end_s = 0.2
"""


def _outside(tmp_path, capsys, sag):
    assert main(["run", write(tmp_path, CASE.format(sag=sag)), "--no-progress"]) == 0
    return [ln for ln in capsys.readouterr().out.splitlines() if "elastic catenary" in ln]


def test_a_deep_sag_is_named_outside_the_model(tmp_path, capsys):
    lines = _outside(tmp_path, capsys, 40.0)
    assert len(lines) == 1 and lines[0].startswith("outside model static tension +6.0 %")
    assert "sag/span 0.125" in lines[0]


def test_the_thesis_line_is_within_the_model(tmp_path, capsys):
    assert _outside(tmp_path, capsys, 9.0) == []
