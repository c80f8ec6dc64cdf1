"""Spans coupled only through the tension: identical spans behave like one span alone."""

import dataclasses

import numpy as np
import pytest

from solver import load_scenario
from tests.conftest import run_frames, series


def _with_spans(sc, n):
    line = dataclasses.replace(sc.line, n_spans=n)
    return dataclasses.replace(sc, line=line, initial=(sc.initial[0],) * n)


@pytest.mark.parametrize("case", ["thesis-8m", "thesis-15m"])
def test_n_identical_spans_equal_one_span(case):
    base = load_scenario(case).with_overrides(t_end_star=3.0)
    histories = {}
    for n in (1, 2, 5):
        _, frames = run_frames(_with_spans(base, n))
        histories[n] = series(frames, "tension_star")
    swing = np.ptp(histories[1])
    assert swing > 0.1  # the case really moves
    assert np.max(np.abs(histories[2] - histories[1])) < 1e-12 * (1 + swing)
    assert np.max(np.abs(histories[5] - histories[1])) < 1e-12 * (1 + swing)


def test_symmetric_start_stays_symmetric():
    _, frames = run_frames("thesis-8m", t_end_star=4.0)
    for f in frames[:: max(1, len(frames) // 20)]:
        z = f.cable_xyz[..., 2]
        assert np.max(np.abs(z - z[:, ::-1])) < 1e-9  # about each span's middle
        assert np.max(np.abs(z[0] - z[1])) < 1e-9  # and both spans alike


def test_asymmetric_start_moves_the_string():
    _, frames = run_frames("thesis-asym", t_end_star=2.0)
    swing = np.array([f.string_swing_deg[0] for f in frames])
    assert np.max(np.abs(swing)) > 1.0
    # the string keeps its length a: the lower end is on the circle around the pivot
    f = frames[-1]
    length = np.linalg.norm(f.string_end_xyz - f.string_pivot_xyz, axis=1)
    assert length == pytest.approx(3.0, rel=1e-12)
    # the cable hangs from the string's lower end, and the spans join there
    assert np.allclose(f.cable_xyz[0, -1], f.string_end_xyz[0], atol=1e-9)
    assert np.allclose(f.cable_xyz[1, 0], f.string_end_xyz[0], atol=1e-9)


def test_far_end_is_fixed():
    for case in ("thesis-asym", "thesis-15m"):
        _, frames = run_frames(case, t_end_star=2.0)
        for f in frames:
            assert f.cable_xyz[0, 0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
            assert f.cable_xyz[-1, -1] == pytest.approx([640.0, 0.0, 0.0], abs=1e-9)
