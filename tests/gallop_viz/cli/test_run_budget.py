"""Before a long or large run `gallop run` says so (estimated steps, memory, time) and refuses one beyond
the machine's memory (issue 19: a 1e7-cells-a-span grid started without a word)."""

from __future__ import annotations

import time

import pytest

from gallop_viz.cli import budget
from gallop_viz.cli.main import main
from solver import load_scenario, simulate
from solver.errors import InputError


def test_the_step_estimate_is_the_run_s(capsys):
    """The steps of a 400,000-cell run from its copy at 64 and 128 cells a span (a CFL step: dt ~ ds),
    against the run itself; an explicit step: the same count at any grid."""
    sc = load_scenario("thesis-8m").with_overrides(cells_per_span=200_000, cfl=0.9, t_end_s=0.5)
    cells, steps, memory, _ = budget.estimate(sc)
    assert cells == 400_000 and memory >= cells * budget.BYTES_PER_CELL
    assert steps == pytest.approx(simulate(sc).n_steps, rel=0.01)
    fixed = load_scenario("thesis-8m").with_overrides(cells_per_span=200, dt_s=1e-4, t_end_s=0.5)
    assert budget.estimate(fixed)[1] == simulate(fixed).n_steps == 5000


def test_a_run_beyond_the_memory_is_refused_in_one_line(capsys):
    sc = load_scenario("thesis-8m").with_overrides(cells_per_span=1_000_000, cfl=0.9)
    with pytest.raises(InputError, match=r"2,000,000 cells x .* beyond this machine's 1 GB"):
        budget.check_run_size(sc, memory_bytes=10**9)  # 2e6 cells x 2 kB > 1 GB, by hand
    budget.check_run_size(sc, memory_bytes=10**12)
    err = capsys.readouterr().err
    assert err.startswith("gallop: note: a large run, 2,000,000 cells x ") and " of compute" in err


def test_gallop_run_refuses_at_once(capsys):
    """1e8 cells a span: 2e8 cells x 2 kB = 400 GB, beyond any machine this runs on; refused before a
    single array is made (within seconds), exit 2."""
    start = time.perf_counter()
    assert main(["run", "thesis-8m", "--cfl", "0.9", "--cells-per-span", "100000000", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gallop: error: 200,000,000 cells x ") and err.count("\n") == 1
    assert "beyond this machine's" in err and time.perf_counter() - start < 30


def test_small_runs_are_not_estimated(monkeypatch):
    monkeypatch.setattr(budget, "estimate", lambda sc: pytest.fail("estimated"))
    budget.check_run_size(load_scenario("thesis-8m"))
