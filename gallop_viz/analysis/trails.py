"""The viewers' galloping-ellipse trails: the recent (y, z) path of each span's worst point so far.

`Trails` tracks, for every output point, the extent of its trajectory in the N_DIRECTIONS directions
of `gallop_viz.analysis.galloping` (the same measure as the run's results), the worst point of each
span (largest total peak-to-peak amplitude so far) and a ring of the last frames, so a viewer can
draw the worst point's recent path and the amplitude so far after every frame. The Rerun sink takes
a batch at once (`update_many`, compiled here: one pass over the batch for all 36 directions; the
same bits as `update` frame by frame, tests/gallop_viz/sinks/test_sinks_trails_batch.py); the Viser
sink calls `update` per frame.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from numba import njit

from gallop_viz.analysis.galloping import TINY_M, directions
from solver import Frame, RunInfo

#: Simulated seconds of motion a viewer's trail shows.
TRAIL_S = 10.0


class Trails:
    """The recent (y, z) path of each span's worst point so far (the point with the largest running
    total peak-to-peak amplitude), for the viewers' galloping-ellipse trails. `update(frame)` at
    every frame; `points()` the trails as (K, 3) arrays [m], one per span (x at the worst point)."""

    def __init__(self, info: RunInfo, trail_s: float = TRAIL_S) -> None:
        dt = max(info.dt_s * info.every_steps, 1e-9)
        self.capacity = int(min(1000, max(16, math.ceil(trail_s / dt))))
        self._dirs = directions()
        self._pmin: np.ndarray | None = None
        self._pmax: np.ndarray | None = None
        self._zmin: np.ndarray | None = None  # while every frame so far had y = 0 exactly
        self._zmax: np.ndarray | None = None
        self._ring: np.ndarray | None = None
        self._n = 0
        #: the last `update_many`'s frames, written into the ring at the next call that reads or writes it
        #: (its batch's history is built from the ring as it was only if that batch asks for its strips)
        self._unwritten: tuple[np.ndarray, int, weakref.ref] | None = None
        self.moving = False  # any out-of-plane motion seen

    def update(self, f: Frame) -> None:
        xyz = np.asarray(f.cable_xyz, dtype=float)
        self._write_ring()
        if self._ring is None:
            self._ring = np.zeros((self.capacity, *xyz.shape))
        self._ring[self._n % self.capacity] = xyz
        self._n += 1
        if self._pmin is None and not xyz[..., 1].any():
            # in the plane so far: the projections are sin(theta) z (theta in [0, pi)), whose
            # extremes are sin(theta) times z's (exactly: rounding is monotonic), so keep z's only
            z = xyz[..., 2]
            if self._zmin is None:
                self._zmin, self._zmax = z.copy(), z.copy()
            else:
                np.minimum(self._zmin, z, out=self._zmin)
                np.maximum(self._zmax, z, out=self._zmax)
            return
        p = self._project(xyz)
        if self._pmin is None:
            self._pmin, self._pmax = p.copy(), p.copy()
            if self._zmin is not None:  # the in-plane frames before this one
                np.minimum(self._pmin, self._sin * self._zmin, out=self._pmin)
                np.maximum(self._pmax, self._sin * self._zmax, out=self._pmax)
        else:
            np.minimum(self._pmin, p, out=self._pmin)
            np.maximum(self._pmax, p, out=self._pmax)
        self.moving = self.moving or bool(np.any(np.abs(xyz[..., 1]) > TINY_M))

    def _project(self, xyz: np.ndarray) -> np.ndarray:
        """Projections y cos(theta) + z sin(theta) of (..., 3) points, (D, ...): one product and one
        sum per element, so the same bits whatever the batch shape (no fused multiply-add)."""
        c = self._dirs[:, 0].reshape(-1, *([1] * (xyz.ndim - 1)))
        s = self._dirs[:, 1].reshape(c.shape)
        return c * xyz[..., 1] + s * xyz[..., 2]

    @property
    def _sin(self) -> np.ndarray:
        return self._dirs[:, 1, None, None]

    def _spread(self) -> np.ndarray:
        """Peak-to-peak extent of each point's projections so far, (D, N, M + 1)."""
        if self._pmin is None:
            return self._sin * self._zmax - self._sin * self._zmin
        return self._pmax - self._pmin

    def worst(self) -> np.ndarray:
        """Index of each span's worst point so far, (N,)."""
        return np.argmax(self._spread().max(axis=0), axis=1)

    def amplitude_m(self) -> np.ndarray:
        """Each span's largest total peak-to-peak amplitude so far [m], (N,)."""
        return self._spread().max(axis=0).max(axis=1)

    def points(self) -> list[np.ndarray]:
        self._write_ring()
        if self._ring is None:
            return []
        k = min(self._n, self.capacity)
        order = (np.arange(self._n - k, self._n)) % self.capacity
        idx = self.worst()
        return [self._ring[order, j, i] for j, i in enumerate(idx)]

    # -- many frames at once (the Rerun sink, at each batch) ------------------------------------------
    def update_many(self, frames: list[Frame], xyz: np.ndarray | None = None) -> Trails.Batch:
        """`update(f)` for each frame in turn (compiled); the batch gives what `moving`,
        `amplitude_m()` and `points()` were after each of them, the same bits
        (tests/gallop_viz/sinks/test_sinks_trails_batch.py). `xyz`: the frames' cable_xyz stacked, if at hand (read
        until the next update: do not change it before). What the batch gives on request only (the
        extremes after each in-plane frame, the trails' history) is computed when asked for."""
        if xyz is None:
            xyz = np.stack([np.asarray(f.cable_xyz, dtype=float) for f in frames])  # (B, N, P, 3)
        self._write_ring()
        b = len(xyz)
        if self._ring is None:
            self._ring = np.zeros((self.capacity, *xyz.shape[1:]))
        n0 = self._n
        self._n = n0 + b
        # the frames that take the in-plane shortcut: those before the first with a nonzero y
        flat = 0
        zprev = None
        if self._pmin is None:
            zprev = (self._zmin, self._zmax)  # the extremes before the batch (replaced, never changed in place)
            first = xyz[0, ..., 2]
            zmin = first.copy() if self._zmin is None else self._zmin.copy()
            zmax = first.copy() if self._zmax is None else self._zmax.copy()
            flat = Trails._fold_planar(xyz, zmin, zmax)
            if flat:
                self._zmin, self._zmax = zmin, zmax
        n_spans = xyz.shape[1]
        worst = np.zeros((b - flat, n_spans), dtype=np.int64)
        amplitude = np.zeros((b - flat, n_spans))
        moving = np.zeros(b, dtype=bool)
        if flat < b:
            if self._pmin is None:  # the first frame out of the plane: the extremes so far, as `update` has them
                shape = (len(self._dirs), *xyz.shape[1:3])
                self._pmin, self._pmax = np.full(shape, np.inf), np.full(shape, -np.inf)
                if self._zmin is not None:
                    self._pmin, self._pmax = self._sin * self._zmin, self._sin * self._zmax
            rest = np.ascontiguousarray(xyz[flat:])
            # no NaN can arise (finite projections, no overflow): plain min/max (the same values)
            plain = Trails._scan(rest, moving[flat:], TINY_M)
            plain = plain and not (np.isnan(self._pmin).any() or np.isnan(self._pmax).any())
            sweep = Trails._sweep_finite if plain else Trails._sweep
            sweep(rest, np.ascontiguousarray(self._dirs), self._pmin, self._pmax, worst, amplitude)
        moving = np.logical_or.accumulate(moving) | self.moving
        self.moving = bool(moving[-1])
        batch = Trails.Batch(self, moving, xyz, n0, flat, zprev, worst, amplitude)
        self._unwritten = (xyz, n0, weakref.ref(batch))
        return batch

    def _write_ring(self) -> None:
        """Write the last `update_many`'s frames into the ring (first giving its batch, if still
        held, the ring as it was)."""
        if self._unwritten is None:
            return
        xyz, n0, ref = self._unwritten
        self._unwritten = None
        batch = ref()
        if batch is not None:
            batch._history_now()
        b, cap = len(xyz), self.capacity
        keep = min(b, cap)
        start = (n0 + b - keep) % cap  # the slots of frames n0 + b - keep ... n0 + b - 1, wrapping once
        first = min(keep, cap - start)
        self._ring[start : start + first] = xyz[b - keep : b - keep + first]
        self._ring[: keep - first] = xyz[b - keep + first :]

    @staticmethod
    @njit(cache=True)
    def _scan(xyz, moving, tiny):  # pragma: no cover - compiled
        """moving[f] = some |y| > tiny in frame f of xyz (B, N, P, 3); returns whether every |y| and
        |z| is below 1e300 (finite, and their projections cannot overflow)."""
        B, N, P, _ = xyz.shape
        plain = True
        for f in range(B):
            m = False
            for n in range(N):
                for i in range(P):
                    y, z = abs(xyz[f, n, i, 1]), abs(xyz[f, n, i, 2])
                    if not (y < 1e300 and z < 1e300):  # NaN too
                        plain = False
                    if y > tiny:
                        m = True
            moving[f] = m
        return plain

    @staticmethod
    @njit(cache=True)
    def _fold_planar(xyz, zmin, zmax):  # pragma: no cover - compiled
        """z's extremes zmin/zmax (N, P) folded in place over the frames of xyz (B, N, P, 3) up to the
        first one with a nonzero y, which it returns (B if none): as `update` folds them with
        np.minimum/np.maximum, the same bits (NaN propagates, a tie keeps the new value)."""
        B, N, P, _ = xyz.shape
        for f in range(B):
            for n in range(N):
                for i in range(P):
                    if xyz[f, n, i, 1] != 0.0:
                        return f
            for n in range(N):
                for i in range(P):
                    v = xyz[f, n, i, 2]
                    a, b = zmin[n, i], zmax[n, i]
                    zmin[n, i] = a if (a < v or a != a) else v
                    zmax[n, i] = b if (b > v or b != b) else v
        return B

    @staticmethod
    @njit(cache=True)
    def _sweep(xyz, dirs, pmin, pmax, worst, amplitude):  # pragma: no cover - compiled
        """`update` then `worst()`, `amplitude_m()` for each frame of xyz (B, N, P, 3), all out of
        the plane's shortcut: pmin/pmax (D, N, P) updated in place, worst/amplitude (B, N) out.
        NaN propagates as in np.minimum/np.maximum/np.max and np.argmax takes the first NaN."""
        B, N, P, _ = xyz.shape
        D = dirs.shape[0]
        lo = np.empty((N, P, D))  # the extremes with the directions innermost
        hi = np.empty((N, P, D))
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    lo[n, i, d], hi[n, i, d] = pmin[d, n, i], pmax[d, n, i]
        c, s = dirs[:, 0].copy(), dirs[:, 1].copy()
        spread = np.empty(P)
        for f in range(B):
            for n in range(N):
                for i in range(P):
                    y, z = xyz[f, n, i, 1], xyz[f, n, i, 2]
                    a, b = lo[n, i], hi[n, i]
                    top = -np.inf
                    for d in range(D):
                        v = c[d] * y + s[d] * z
                        m = v if (v < a[d] or v != v) else a[d]
                        x = v if (v > b[d] or v != v) else b[d]
                        a[d], b[d] = m, x
                        sp = x - m
                        if top == top and (sp > top or sp != sp):  # a NaN stays
                            top = sp
                    spread[i] = top
                best, at = spread[0], 0
                for i in range(1, P):
                    if best != best:
                        break
                    if spread[i] > best or spread[i] != spread[i]:
                        best, at = spread[i], i
                worst[f, n], amplitude[f, n] = at, best
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    pmin[d, n, i], pmax[d, n, i] = lo[n, i, d], hi[n, i, d]

    @staticmethod
    @njit(cache=True)
    def _sweep_finite(xyz, dirs, pmin, pmax, worst, amplitude):  # pragma: no cover - compiled
        """`_sweep` when no NaN can arise (finite y, z below 1e300, no NaN in pmin/pmax): plain
        min/max, the directions' loop free of branches (~3x faster)."""
        B, N, P, _ = xyz.shape
        D = dirs.shape[0]
        lo = np.empty((N, P, D))
        hi = np.empty((N, P, D))
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    lo[n, i, d], hi[n, i, d] = pmin[d, n, i], pmax[d, n, i]
        c, s = dirs[:, 0].copy(), dirs[:, 1].copy()
        for f in range(B):
            for n in range(N):
                best, at = -np.inf, 0
                for i in range(P):
                    y, z = xyz[f, n, i, 1], xyz[f, n, i, 2]
                    a, b = lo[n, i], hi[n, i]
                    top = -np.inf  # the spreads are >= +0: the largest is the same as from the first one on
                    for d in range(D):
                        v = c[d] * y + s[d] * z
                        m = min(a[d], v)
                        x = max(b[d], v)
                        a[d] = m
                        b[d] = x
                        top = max(top, x - m)
                    if i == 0 or top > best:
                        best, at = top, i
                worst[f, n], amplitude[f, n] = at, best
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    pmin[d, n, i], pmax[d, n, i] = lo[n, i, d], hi[n, i, d]

    @staticmethod
    @njit(cache=True)
    def _planar(zmin, zmax, sin, worst, amplitude):  # pragma: no cover - compiled
        """`worst()`, `amplitude_m()` in the plane's shortcut, for rows of extremes zmin/zmax (S, N, P)."""
        S, N, P = zmin.shape
        for r in range(S):
            for n in range(N):
                best, at = -np.inf, 0
                for i in range(P):
                    top = -np.inf
                    for d in range(sin.shape[0]):
                        sp = sin[d] * zmax[r, n, i] - sin[d] * zmin[r, n, i]
                        if sp > top or sp != sp:  # a NaN stays
                            top = sp
                    if i == 0 or (best == best and (top > best or top != top)):
                        best, at = top, i
                worst[r, n], amplitude[r, n] = at, best

    class Batch:
        """What `Trails.update_many` saw: per frame of the batch, `moving` (B,), and on request
        `amplitude(rows)` and `strips(rows)`: `amplitude_m()` and `points()` after those frames."""

        def __init__(self, trails, moving, xyz, n0, flat, zprev, worst, amplitude) -> None:
            self.moving = moving
            self._trails, self._xyz, self._n0, self._cap = trails, xyz, n0, trails.capacity
            self._held = min(n0, trails.capacity)
            self._flat, self._zprev, self._sin = flat, zprev, np.ascontiguousarray(trails._dirs[:, 1])
            self._zmin = self._zmax = None
            self._history = None
            self._worst, self._amplitude = worst, amplitude

        def _history_now(self) -> np.ndarray:
            """Frames n0 - held ... n0 + B - 1 (the ring before the batch, then the batch)."""
            if self._history is None:
                ring, n0 = self._trails._ring, self._n0
                self._history = np.concatenate([ring[np.arange(n0 - self._held, n0) % self._cap], self._xyz])
                self._xyz = None
            return self._history

        def _extremes(self) -> tuple[np.ndarray, np.ndarray]:
            """z's extremes after each in-plane frame of the batch, (flat, N, P) each."""
            if self._zmin is None:
                z, (lo, hi) = self._history_z(), self._zprev
                lo = z if lo is None else np.concatenate([lo[None], z])
                hi = z if hi is None else np.concatenate([hi[None], z])
                self._zmin = np.minimum.accumulate(lo, axis=0)[-self._flat :]
                self._zmax = np.maximum.accumulate(hi, axis=0)[-self._flat :]
            return self._zmin, self._zmax

        def _history_z(self) -> np.ndarray:
            xyz = self._xyz if self._xyz is not None else self._history[self._held :]
            return xyz[: self._flat, ..., 2]

        def _rows(self, rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """(rows, worst (S, N), amplitude (S, N)) after each of the frames `rows`."""
            rows = np.asarray(rows, dtype=np.int64)
            n_spans = self._worst.shape[1]
            worst, amplitude = np.zeros((len(rows), n_spans), dtype=np.int64), np.zeros((len(rows), n_spans))
            planar = rows < self._flat
            if planar.any():
                r = rows[planar]
                zmin, zmax = self._extremes()
                w, a = np.zeros((len(r), n_spans), dtype=np.int64), np.zeros((len(r), n_spans))
                Trails._planar(zmin[r], zmax[r], self._sin, w, a)
                worst[planar], amplitude[planar] = w, a
            rest = rows[~planar] - self._flat
            worst[~planar], amplitude[~planar] = self._worst[rest], self._amplitude[rest]
            return rows, worst, amplitude

        def amplitude(self, rows) -> np.ndarray:
            """`amplitude_m()` after each of the frames `rows` (indices into the batch), (S, N)."""
            return self._rows(rows)[2]

        def strips(self, rows, dtype=None) -> list:
            """For each span, `points()` after each of the frames `rows` (ascending indices into the
            batch): an (S, K, 3) array when they all have K points, else a list of (K_s, 3) arrays.
            `dtype`: the points converted to it (np.float32 for a viewer: the history converted once)."""
            rows, worst, _ = self._rows(rows)
            if not len(rows):
                return []
            ends = self._held + 1 + rows  # one past each frame's row in the history
            k = np.minimum(self._n0 + 1 + rows, self._cap)
            h = self._history_now()
            if dtype is not None:
                h = h.astype(dtype, copy=False)
            if (k == k[0]).all():
                t = (ends - k[0])[:, None] + np.arange(k[0])  # (S, K): rows of the history
                flat, (n_spans, n_pts) = h.reshape(-1, 3), h.shape[1:3]  # h[t, j, w] = flat[(t N + j) P + w]
                return [np.take(flat, (t * n_spans + j) * n_pts + worst[:, j, None], axis=0) for j in range(n_spans)]
            return [
                [h[e - m : e, j, w] for e, m, w in zip(ends, k, worst[:, j], strict=True)]
                for j in range(worst.shape[1])
            ]
