"""Clearance between the conductors of a line (issue 20, part 2): per frame, the smallest distance between every
pair of conductors (the CSV, the recordings, the viewers); `gallop_viz.analysis.clearance` folds a run's minima.

The conductors share the towers, so their rows of a frame's `cable_xyz` (`LineGeometry.row_conductor`) hang in
the same spans with the same number of points, and a point of one sits at about the same along-line position
as the point of the same index of the other (the points move along the line by O(eps^2 L) only). The distance
of a pair in a span is the smallest distance from a point of either cable to the two segments of the other at
that position and its neighbours (point p against the segments p-1..p and p..p+1): exact for cables whose
closest approach is at a point of either, within a segment's sag of it otherwise.
"""

from __future__ import annotations

import numpy as np

from gallop_viz.sinks.drawing import chord_x, rest_shape_m
from solver.run.frames import LineGeometry, RunInfo


def pairs(geometry: LineGeometry) -> list[tuple[int, int]]:
    """Every pair (i, j), i < j, of the line's conductors (none on a line of one)."""
    n = len(geometry.conductors)
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


def pair_names(geometry: LineGeometry) -> list[str]:
    """"A_B" for each of `pairs` (the CSV's clearance_<A>_<B>_m)."""
    c = geometry.conductors
    return [f"{c[i].name}_{c[j].name}" for i, j in pairs(geometry)]


def _to_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points p to segments a-b (all (..., 3)) and the closest points on the segments."""
    ab = b - a
    t = np.einsum("...k,...k->...", p - a, ab) / np.maximum(np.einsum("...k,...k->...", ab, ab), 1e-300)
    q = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    d = p - q
    return np.sqrt(np.einsum("...k,...k->...", d, d)), q


def pair_clearance(cable: np.ndarray, geometry: LineGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of frames' cables (B, R, P, 3): (distance of each pair (B, pairs) [m], where (B, pairs, 2) as (span from 0,
    point index) of the first conductor's closest point, and the two closest points (B, pairs, 2, 3) [m])."""
    b, n = cable.shape[0], geometry.n_spans
    pp = pairs(geometry)
    dist = np.empty((b, len(pp)))
    where = np.zeros((b, len(pp), 2), dtype=np.int64)
    ends = np.empty((b, len(pp), 2, 3))
    for k, (i, j) in enumerate(pp):
        u, v = cable[:, i * n : (i + 1) * n], cable[:, j * n : (j + 1) * n]  # (B, N, P, 3)
        cands = []  # (distance (B, N, P - 1), point on u, point on v, index of the point on u)
        for lo in (0, 1):  # point p against segment p..p+1 (lo = 0) and point p + 1 against it (lo = 1)
            pu = u[:, :, lo : u.shape[2] - 1 + lo]
            d, q = _to_segments(pu, v[:, :, :-1], v[:, :, 1:])
            cands.append((d, pu, q, lo))
            pv = v[:, :, lo : v.shape[2] - 1 + lo]
            d, q = _to_segments(pv, u[:, :, :-1], u[:, :, 1:])
            cands.append((d, q, pv, lo))
        stack = np.stack([c[0] for c in cands], axis=1).reshape(b, -1)  # (B, 4 N (P - 1))
        best = stack.argmin(axis=1)
        dist[:, k] = stack[np.arange(b), best]
        c, rest = np.divmod(best, n * (u.shape[2] - 1))
        span, seg = np.divmod(rest, u.shape[2] - 1)
        f = np.arange(b)
        on_u = np.stack([x[1] for x in cands], axis=1)[f, c, span, seg]  # (B, 3)
        on_v = np.stack([x[2] for x in cands], axis=1)[f, c, span, seg]
        where[:, k, 0], where[:, k, 1] = span, seg + np.array([x[3] for x in cands])[c]
        ends[:, k, 0], ends[:, k, 1] = on_u, on_v
    return dist, where, ends


def static_spacing_m(info: RunInfo) -> np.ndarray:
    """(pairs,) each pair's smallest distance at rest in still air [m] (`drawing.rest_shape_m`)."""
    g, p = info.geometry, info.cells_per_span + 1
    y0, z0 = rest_shape_m(info, p)
    x = np.tile(chord_x(g, p), (g.n_conductors, 1))
    rest = np.stack([x, np.broadcast_to(y0, z0.shape), z0], axis=-1)[None]
    return pair_clearance(rest, g)[0][0]
