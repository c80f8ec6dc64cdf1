"""Shared helpers for the tests."""

from __future__ import annotations

import numpy as np
import pytest

from solver import Simulation, load_scenario

try:  # property-based tests: a fixed, reproducible set in CI; --hypothesis-profile=deep searches at random
    from hypothesis import settings

    settings.register_profile("ci", max_examples=80, derandomize=True)
    settings.register_profile("deep", max_examples=3000, derandomize=False)
    settings.load_profile("ci")
except ImportError:  # the fuzz tests skip themselves
    pass


def run_frames(name_or_scenario, **overrides):
    """Run a scenario (name or Scenario) with overrides; return (sim, list of frames)."""
    sc = load_scenario(name_or_scenario) if isinstance(name_or_scenario, str) else name_or_scenario
    if overrides:
        sc = sc.with_overrides(**overrides)
    sim = Simulation(sc)
    return sim, list(sim.frames())


def series(frames, attr: str) -> np.ndarray:
    return np.array([getattr(f, attr) for f in frames])


@pytest.fixture
def allow_slack_starts(monkeypatch):
    """Every scheme takes a cable released slack (kernel tests run ader3/ader4/ader5 on thesis-6m and -asym to
    compare kernels; `gallop run` refuses them there: tests/solver/run/test_slack_energy.py)."""
    from solver import schemes

    for name in schemes.names():
        monkeypatch.setattr(schemes.get(name), "slack_start", True)


@pytest.fixture
def thesis_names() -> list[str]:
    return ["thesis-steady", "thesis-8m", "thesis-6m", "thesis-15m", "thesis-asym"]
