"""Compiled per-frame extremes of `galloping.GallopingSink.write` (the same formulas as its numpy
version, kept as the reference in `frame_extremes_numpy`; tests/test_galloping.py compares them)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def frame_extremes(cable, pivots, ends, tension):  # pragma: no cover - compiled
    """(largest clamp tension: the span's horizontal tension `tension[n]` times |segment| / |dx| of its
    end segments (nan if a dx is 0), largest string swing from vertical, along the line and across it
    [deg]; -1 without strings)."""
    N, P, _ = cable.shape
    clamp = 0.0
    ok = True
    for n in range(N):
        for a, b in ((0, 1), (P - 2, P - 1)):
            sx = cable[n, b, 0] - cable[n, a, 0]
            sy = cable[n, b, 1] - cable[n, a, 1]
            sz = cable[n, b, 2] - cable[n, a, 2]
            dx = abs(sx)
            if not dx > 0.0:
                ok = False
            else:
                clamp = max(clamp, tension[n] * (math.sqrt(sx * sx + sy * sy + sz * sz) / dx))
    if not ok:
        clamp = math.nan
    swing = along = across = -1.0
    for k in range(pivots.shape[0]):
        rx, ry, rz = ends[k, 0] - pivots[k, 0], ends[k, 1] - pivots[k, 1], ends[k, 2] - pivots[k, 2]
        down = max(-rz, 1e-12)
        swing = max(swing, math.degrees(math.atan2(math.hypot(rx, ry), down)))
        along = max(along, math.degrees(math.atan2(abs(rx), down)))
        across = max(across, math.degrees(math.atan2(abs(ry), down)))
    return clamp, swing, along, across


@njit(cache=True)
def batch_extremes(cable, pivots, ends, tension):  # pragma: no cover - compiled
    """`frame_extremes` of B frames: cable (B, N, P, 3), pivots and ends (B, K, 3), tension (B, N);
    returns clamp (B,) and (swing, along, across) (B, 3)."""
    b = cable.shape[0]
    clamp = np.empty(b)
    swings = np.empty((b, 3))
    for f in range(b):
        c, s, a, x = frame_extremes(cable[f], pivots[f], ends[f], tension[f])
        clamp[f] = c
        swings[f, 0], swings[f, 1], swings[f, 2] = s, a, x
    return clamp, swings


def frame_extremes_numpy(cable: np.ndarray, pivots: np.ndarray, ends: np.ndarray, tension: np.ndarray) -> tuple:
    """The numpy reference of `frame_extremes`."""
    seg = np.concatenate([cable[:, 1] - cable[:, 0], cable[:, -1] - cable[:, -2]])
    dx = np.abs(seg[:, 0])
    T2 = np.concatenate([tension, tension])
    stretch = float(np.max(T2 * (np.linalg.norm(seg, axis=1) / dx))) if np.all(dx > 0) else math.nan
    if not len(pivots):
        return stretch, -1.0, -1.0, -1.0
    r = np.asarray(ends) - np.asarray(pivots)
    down = np.maximum(-r[:, 2], 1e-12)
    swing = float(np.degrees(np.arctan2(np.hypot(r[:, 0], r[:, 1]), down)).max())
    along = float(np.degrees(np.arctan2(np.abs(r[:, 0]), down)).max())
    across = float(np.degrees(np.arctan2(np.abs(r[:, 1]), down)).max())
    return stretch, swing, along, across
