"""The interphase spacers' forces over a run (issue 20, part 4): `SpacerPeaks` folds batches into each spacer's
smallest and largest axial force (tension +) with their times; the summary's `spacer` lines."""

from __future__ import annotations

import numpy as np

from solver.run.batch import FrameBatch
from solver.run.frames import RunInfo


class SpacerPeaks:
    def __init__(self, info: RunInfo) -> None:
        self.spacers = getattr(info, "spacers", ())
        n = len(self.spacers)
        self.low, self.high = np.full(n, np.inf), np.full(n, -np.inf)
        self.t_low, self.t_high = np.zeros(n), np.zeros(n)

    def add(self, batch: FrameBatch) -> None:
        f = batch.spacer_force_N
        if f is None or not len(batch):
            return
        for k in range(f.shape[1]):
            i, j = int(np.argmin(f[:, k])), int(np.argmax(f[:, k]))
            if f[i, k] < self.low[k]:
                self.low[k], self.t_low[k] = f[i, k], batch.t_s[i]
            if f[j, k] > self.high[k]:
                self.high[k], self.t_high[k] = f[j, k], batch.t_s[j]

    def lines(self) -> list[str]:
        out = []
        for k, sp in enumerate(self.spacers):
            if not np.isfinite(self.high[k]):
                continue
            out.append(
                f"spacer {k + 1:<5d} {sp.label}, {sp.length_m:.3f} m long: force {self.low[k]:.1f} N (t = "
                f"{self.t_low[k]:.2f} s) .. {self.high[k]:.1f} N (t = {self.t_high[k]:.2f} s), tension +"
            )
        return out
