"""Regression on logged tensions: re-run the thesis cases and compare with recordings/golden/.

The goldens were made by `python bench/make_goldens.py` (settings in recordings/README.md). A
re-run on the same machine reproduces them bit for bit; TOL_REL leaves room for floating-point
noise across machines (~1e-12) and catches any change of the numerics: a 1e-9 relative error in
the tension given to each step already moves the histories by ~1.7e-9, a 1e-6 error by ~1.7e-6.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from gallop_viz.analysis.compare import Series, compare, failures
from gallop_viz.recording.reader import open_recording
from solver import Simulation, load_scenario, schemes
from solver.scenario import parse_scenario
from solver.schemes.upwind import Upwind

GOLDEN = Path(__file__).resolve().parents[3] / "recordings" / "golden"
CASES = ("thesis-steady", "thesis-8m", "thesis-6m", "thesis-15m", "thesis-asym")
THESIS_NUMERICS = dict(scheme="upwind", cells_per_span=100, dt_star=1e-3, t_end_star=10.0, every_steps=10)
#: Largest tension difference as a fraction of the golden peak tension.
TOL_REL = 1e-8
#: Largest difference of cable positions [m].
TOL_DISP_M = 1e-6


def check_case(case: str, **overrides) -> list[str]:
    """Re-run a golden case from the scenario stored in it; the failures, each naming the case."""
    rec = open_recording(GOLDEN / f"{case}.mcap")
    assert rec.complete, f"{case}: golden recording is {rec.status}"
    scenario = parse_scenario(tomllib.loads(rec.scenario_toml), case).with_overrides(**overrides)
    frames = list(Simulation(scenario).frames())
    golden = Series(f"golden {case}", rec.t_s, rec.tension_N, *rec.geometry())
    c = compare(golden, Series.from_frames(f"re-run {case}", frames))
    return [f"{case}: {msg}" for msg in failures(c, tol_rel=TOL_REL, tol_disp_m=TOL_DISP_M)]


@pytest.mark.parametrize("case", CASES)
def test_thesis_case_reproduces_its_golden_tensions(case):
    bad = check_case(case)
    assert not bad, "numerics changed (regenerate with bench/make_goldens.py only on purpose):\n" + "\n".join(bad)


@pytest.mark.parametrize("case", CASES)
def test_golden_holds_the_shipped_case_with_thesis_numerics(case):
    rec = open_recording(GOLDEN / f"{case}.mcap")
    stored = parse_scenario(tomllib.loads(rec.scenario_toml), case, f"shipped:{case}")
    shipped = load_scenario(case).with_overrides(**THESIS_NUMERICS)
    assert stored == shipped, f"{case}: the shipped scenario changed since the golden was made"
    assert len(rec.scalars) == 1001  # tensions at every output frame (every 10 of 10,000 steps)
    assert len(rec.geometry_times_ns) == 101  # geometry decimated to every 10th frame


class UpwindNudged(Upwind):
    name = "upwind-nudged-1e-6"

    def step(self, T: float, t_star: float, dt_star: float) -> None:
        super().step(T * (1 + 1e-6), t_star, dt_star)


def test_a_change_in_numerics_fails_naming_the_case_and_the_size(monkeypatch):
    monkeypatch.setitem(schemes._REGISTRY, UpwindNudged.name, UpwindNudged)
    bad = check_case("thesis-8m", scheme=UpwindNudged.name)
    assert bad and all(m.startswith("thesis-8m: ") for m in bad)
    tension = next(m for m in bad if "tension differs by" in m)
    size_N = float(tension.split("differs by ")[1].split(" N")[0])
    assert 1e-3 < size_N < 1.0  # a 1e-6 nudge: centi-newtons on a 21 kN peak, still caught
    # a changed time step is caught too
    assert check_case("thesis-asym", dt_star=1.0001e-3)
