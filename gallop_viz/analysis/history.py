"""The trajectories a `GallopingSink` keeps: (t, y, z) of every span's points, float32, thinned by two whenever
the held frames reach their cap, so a long run costs bounded memory (`galloping.HISTORY_MAX`)."""

from __future__ import annotations

import numpy as np


class History:
    """Thinned (t, yz) history of every output point: at most `cap` frames. Frame n (counted from 0) is
    kept while n is a multiple of the stride; when `cap` are held and one more comes, every other one
    is dropped and the stride doubles. Arrays grow by doubling (a short run holds little)."""

    def __init__(self, cap: int) -> None:
        self.cap, self.stride, self.size, self._n = cap, 1, 0, 0
        self._t = np.empty(0)
        self._yz: np.ndarray | None = None  # (room, N, P, 2) float32

    def extend(self, t: np.ndarray, yz: np.ndarray) -> None:
        """The frames of a batch: times t (B,) [s], yz (B, N, P, 2) [m]."""
        n, j = len(t), 0
        while j < n:
            first = j + (-self._n) % self.stride  # the batch's next frame whose counter the stride divides
            room = self.cap + 1 - self.size  # the append that makes cap + 1 thins
            count = min(room, max(0, -(-(n - first) // self.stride)))
            kept = slice(first, first + self.stride * (count - 1) + 1, self.stride)
            self._put(t[kept], yz[kept])
            done = first + self.stride * (count - 1) + 1 if count == room else n
            if self.size > self.cap:
                half = (self.size + 1) // 2
                self._t[:half] = self._t[: self.size : 2]  # numpy copies overlapping ranges safely
                self._yz[:half] = self._yz[: self.size : 2]
                self.size = half
                self.stride *= 2
            self._n += done - j
            j = done

    def reserve(self, frames: int) -> None:
        """Room for `frames` more (at most cap + 1 in all) at once: a run knows how many frames it gives."""
        self._room = min(self.cap + 1, self.size + max(frames, 0))

    def _put(self, t: np.ndarray, yz: np.ndarray) -> None:
        k = len(t)
        if not k:
            return
        if self._yz is None:
            self._yz = np.empty((0, *yz.shape[1:]), dtype=np.float32)
        if self.size + k > len(self._t):
            room = min(self.cap + 1, max(2 * len(self._t), self.size + k, getattr(self, "_room", 0), 16))
            t_new, yz_new = np.empty(room), np.empty((room, *yz.shape[1:]), dtype=np.float32)
            t_new[: self.size], yz_new[: self.size] = self._t[: self.size], self._yz[: self.size]
            self._t, self._yz = t_new, yz_new
        self._t[self.size : self.size + k] = t
        self._yz[self.size : self.size + k] = yz
        self.size += k

    @property
    def t(self) -> np.ndarray:
        return self._t[: self.size]

    @property
    def yz(self) -> np.ndarray:
        """(T, N, P, 2) float32."""
        return self._yz[: self.size] if self._yz is not None else np.zeros((0, 0, 0, 2), dtype=np.float32)
