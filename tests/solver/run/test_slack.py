"""Slack (T* <= 0): handled as a cable that carries no compression, never NaN (MODEL.md section 4)."""

import math

import numpy as np
import pytest

from tests.conftest import run_frames, series


@pytest.mark.parametrize(
    "case, starts_slack",
    [("thesis-6m", True), ("thesis-15m", False), ("thesis-asym", True)],
)
def test_slack_cases_run_finite_and_report_slack(case, starts_slack):
    sim, frames = run_frames(case)
    assert frames[-1].t_star == pytest.approx(10.0)
    T = series(frames, "tension_N")
    assert np.all(np.isfinite(T)) and np.all(T >= 0.0)
    for f in frames:
        assert np.all(np.isfinite(f.cable_xyz))
        assert math.isfinite(f.energy_J)
    slack = series(frames, "slack")
    assert slack.any()
    assert slack[0] == starts_slack
    assert np.all(T[slack] == 0.0)
    assert sim.stats.slack_intervals_star and sim.stats.slack_time_star > 0
    for a, b in sim.stats.slack_intervals_star:
        assert 0 <= a < b <= 10.0 + 1e-9


def test_15m_goes_slack_near_thesis_time():
    # MODEL.md: the 15 m case first goes slack at t* ~ 0.18
    sim, _ = run_frames("thesis-15m", t_end_star=1.0)
    first = sim.stats.slack_intervals_star[0][0]
    assert 0.12 < first < 0.25


def test_no_slack_cases_never_slack():
    for case in ("thesis-steady", "thesis-8m"):
        sim, frames = run_frames(case)
        assert not series(frames, "slack").any()
        assert sim.stats.slack_time_star == 0.0
