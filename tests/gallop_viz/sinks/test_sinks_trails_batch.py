"""`Trails.update_many` (the Rerun sink's batched trails) gives, after every frame, the bits that
`update` frame by frame gives: `moving`, `amplitude_m()` and `points()`, across the in-plane
shortcut, its end, batch and chunk boundaries and the ring's wrap-around."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gallop_viz.analysis.galloping import TINY_M
from gallop_viz.analysis.trails import Trails
from tests.gallop_viz.analysis.test_galloping import base_info, synthetic_frames, wind_info  # noqa: F401 (fixture)


def frame_by_frame(info, frames, trail_s):
    t = Trails(info, trail_s=trail_s)
    out = []
    for f in frames:
        t.update(f)
        out.append((t.moving, t.amplitude_m(), t.points()))
    return out


def batched(info, frames, trail_s, cuts):
    t = Trails(info, trail_s=trail_s)
    out = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        batch = t.update_many(frames[a:b])
        rows = np.arange(b - a)
        amp, strips = batch.amplitude(rows), batch.strips(rows)
        for j in rows:
            out.append((bool(batch.moving[j]), amp[j], [s[j] for s in strips]))
    return t, out


def same(want, got):
    assert len(want) == len(got)
    for (m0, a0, p0), (m1, a1, p1) in zip(want, got, strict=True):
        assert m0 == m1
        assert np.array_equal(a0, a1, equal_nan=True)
        assert len(p0) == len(p1) and all(np.array_equal(x, y, equal_nan=True) for x, y in zip(p0, p1, strict=True))


@pytest.fixture(scope="module")
def frames(base_info):  # noqa: F811
    info = wind_info(base_info, wind_speed_m_s=10.0)
    moving = list(synthetic_frames(info, amp_z=1.0, amp_y=0.5, t_end=8.0))
    flat = [dataclasses.replace(f, cable_xyz=f.cable_xyz * [1.0, 0.0, 1.0]) for f in moving[:45]]
    tiny = flat[20].cable_xyz.copy()
    tiny[0, 3, 1] = TINY_M / 10  # leaves the shortcut without counting as motion
    mixed = flat[:20] + [dataclasses.replace(flat[20], cable_xyz=tiny)] + flat[21:] + moving[45:]
    return info, {"flat": flat, "mixed": mixed, "late": flat + moving[45:], "moving": moving}


@pytest.mark.parametrize("which", ["flat", "mixed", "late", "moving"])
@pytest.mark.parametrize("kind", ["one", "uneven", "single"])
def test_update_many_equals_update_frame_by_frame(frames, which, kind):
    info, runs = frames
    seq = runs[which]
    n = len(seq)
    cuts = {"one": [0, n], "uneven": [0, 3, 4, 21, 22, 60, n], "single": list(range(n + 1))}[kind]
    cuts = sorted({c for c in cuts if c <= n} | {n})
    want = frame_by_frame(info, seq, trail_s=1.5)  # capacity 16+: the ring wraps
    t, got = batched(info, seq, 1.5, cuts)
    same(want, got)
    ref = Trails(info, trail_s=1.5)
    for f in seq:
        ref.update(f)
    assert t.moving == ref.moving and np.array_equal(t.worst(), ref.worst())
    t.update(seq[-1])  # the state after a batch goes on frame by frame
    ref.update(seq[-1])
    assert all(np.array_equal(a, b) for a, b in zip(t.points(), ref.points(), strict=True))


def test_strips_of_some_rows_and_ragged_lengths(frames):
    info, runs = frames
    seq = runs["moving"][:40]
    t = Trails(info, trail_s=3.0)  # capacity > 16: the trails still grow over the first frames
    batch = t.update_many(seq)
    rows = np.array([0, 5, 17, 33, 39])
    want = frame_by_frame(info, seq, trail_s=3.0)
    strips, amp = batch.strips(rows), batch.amplitude(rows)
    for i, j in enumerate(rows):
        assert all(np.array_equal(s[i], w) for s, w in zip(strips, want[j][2], strict=True))
        assert np.array_equal(amp[i], want[j][1])
    assert batch.strips(np.array([], dtype=int)) == [] and batch.amplitude([]).size == 0


def test_non_finite_values_take_the_exact_path(frames):
    info, runs = frames
    seq = list(runs["moving"][:30])
    for j, bad in ((5, np.nan), (12, np.inf), (20, -np.inf)):
        xyz = seq[j].cable_xyz.copy()
        xyz[j % 2, 3 + j, 1 + j % 2] = bad
        seq[j] = dataclasses.replace(seq[j], cable_xyz=xyz)
    big = seq[25].cable_xyz.copy()
    big[0, 1, 1] = 1e305  # finite, but its projections could overflow
    seq[25] = dataclasses.replace(seq[25], cable_xyz=big)
    for cuts in ([0, 30], [0, 4, 5, 6, 13, 30], list(range(31))):
        with np.errstate(invalid="ignore", over="ignore"):
            want = frame_by_frame(info, seq, trail_s=1.0)
            _, got = batched(info, seq, 1.0, cuts)
        same(want, got)
