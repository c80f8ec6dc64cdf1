"""Clearance between the conductors of a line (issue 20, part 2): per frame, the smallest distance between every
pair of conductors (`Frame.clearance_m`, `FrameBatch.clearance_m`; the CSV, the recordings and the summary take
it from there, the viewers' closest-pair segment from `pair_clearance`).

The conductors share the towers, so their rows of a frame's `cable_xyz` (`LineGeometry.row_conductor`) hang in
the same spans with the same number of points, and a point of one sits at about the same along-line position
as the point of the same index of the other (the points move along the line by O(eps^2 L) only). The distance
of a pair in a span is the smallest exact distance between segment p of one cable and the segments p - 1, p and
p + 1 of the other (the closest points of two segments, Ericson, Real-Time Collision Detection, 5.1.9): the
distance between the two polylines wherever their closest approach is within a segment of the same position.
"""

from __future__ import annotations

import numpy as np

from solver.run.frames import LineGeometry


def pairs(geometry: LineGeometry) -> list[tuple[int, int]]:
    """Every pair (i, j), i < j, of the line's conductors (none on a line of one)."""
    n = len(geometry.conductors)
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


def pair_names(geometry: LineGeometry) -> list[str]:
    """ "A_B" for each of `pairs` (the CSV's clearance_<A>_<B>_m)."""
    c = geometry.conductors
    return [f"{c[i].name}_{c[j].name}" for i, j in pairs(geometry)]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", a, b)


def segment_distance(p1, q1, p2, q2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance between segments p1-q1 and p2-q2 (all (..., 3), of non-zero length) and their closest points."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    b, c = _dot(d1, d2), _dot(d1, r)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s0 = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)  # parallel: any s
        t0 = (b * s0 + f) / e
        s = np.where(t0 < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t0 > 1.0, np.clip((b - c) / a, 0.0, 1.0), s0))
    t = np.clip(t0, 0.0, 1.0)
    c1, c2 = p1 + s[..., None] * d1, p2 + t[..., None] * d2
    gap = c1 - c2
    return np.sqrt(_dot(gap, gap)), c1, c2


def pair_clearance(cable: np.ndarray, geometry: LineGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of frames' cables (B, R, P, 3): (distance of each pair (B, pairs) [m], where (B, pairs, 2) as (span from 0,
    segment index) on the first conductor of the pair, and the two closest points (B, pairs, 2, 3) [m])."""
    b, n = cable.shape[0], geometry.n_spans
    pp = pairs(geometry)
    dist = np.empty((b, len(pp)))
    where = np.zeros((b, len(pp), 2), dtype=np.int64)
    ends = np.empty((b, len(pp), 2, 3))
    f = np.arange(b)
    for k, (i, j) in enumerate(pp):
        u, v = cable[:, i * n : (i + 1) * n], cable[:, j * n : (j + 1) * n]  # (B, N, P, 3)
        u0, u1, v0, v1 = u[:, :, :-1], u[:, :, 1:], v[:, :, :-1], v[:, :, 1:]
        m = u0.shape[2]  # segments a span
        cands = [segment_distance(u0, u1, v0, v1)]  # segment p of u against p, p - 1 and p + 1 of v
        for lo, hi in ((1, 0), (0, 1)):  # u's p against v's p - 1 (lo = 1), v's p + 1 (hi = 1)
            d, c1, c2 = segment_distance(u0[:, :, lo : m - hi], u1[:, :, lo : m - hi], v0[:, :, hi : m - lo],
                                         v1[:, :, hi : m - lo])  # fmt: skip
            pad = [(0, 0), (0, 0), (lo, hi)]
            cands.append(
                (np.pad(d, pad, constant_values=np.inf), np.pad(c1, pad + [(0, 0)]), np.pad(c2, pad + [(0, 0)]))
            )
        stack = np.stack([c[0] for c in cands], axis=1).reshape(b, -1)  # (B, 3 N m)
        best = stack.argmin(axis=1)
        c, rest = np.divmod(best, n * m)
        span, seg = np.divmod(rest, m)
        dist[:, k] = stack[f, best]
        ends[:, k, 0] = np.stack([x[1] for x in cands], axis=1)[f, c, span, seg]
        ends[:, k, 1] = np.stack([x[2] for x in cands], axis=1)[f, c, span, seg]
        where[:, k, 0], where[:, k, 1] = span, seg
    return dist, where, ends
