"""Each pair of conductors' smallest distance over a run (issue 20, part 2): `ClearanceLow` folds batches; the
summary's `clearance` lines and the sweep's columns take it (per frame: `solver.run.clearance`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gallop_viz.analysis.ellipse_check import check_text, pair_checks
from gallop_viz.sinks.drawing import chord_x, rest_shape_m
from solver.run.batch import FrameBatch
from solver.run.clearance import pair_clearance, pair_names, pairs
from solver.run.frames import RunInfo


def static_spacing_m(info: RunInfo) -> np.ndarray:
    """(pairs,) each pair's smallest distance at rest in still air [m] (`drawing.rest_shape_m`)."""
    g, p = info.geometry, info.cells_per_span + 1
    y0, z0 = rest_shape_m(info, p)
    x = np.tile(chord_x(g, p), (g.n_conductors, 1))
    rest = np.stack([x, np.broadcast_to(y0, z0.shape), z0], axis=-1)[None]
    return pair_clearance(rest, g)[0][0]


#: Frames of pair distances a ClearanceLow with history keeps at most (then every other one).
HISTORY_MAX = 20000


@dataclass
class PairLow:
    """One pair's smallest distance over a run [m], when [s], in which span (from 0) and where along it [m]."""

    name: str
    clearance_m: float = math.inf
    t_s: float = 0.0
    span: int = 0
    x_m: float = 0.0


class ClearanceLow:
    """Folds batches into each pair's minimum over the run (`lows`, in `pairs` order)."""

    def __init__(self, info: RunInfo, history: bool = False) -> None:
        self.geometry = info.geometry
        #: with `history`: (t_s, pair distances) of the frames, thinned by two beyond HISTORY_MAX frames
        self.history: list[tuple[float, np.ndarray]] = []
        self._keep, self._every, self._seen = history, 1, 0
        self.names = pair_names(info.geometry)
        self.lows = [PairLow(name.replace("_", "-")) for name in self.names]
        self.static_m = static_spacing_m(info) if self.names else np.zeros(0)

    def add(self, batch: FrameBatch) -> np.ndarray:
        """Fold a batch in; returns its pair distances (B, pairs)."""
        if not self.names or not len(batch):
            return np.zeros((len(batch), 0))
        dist = batch.clearance_m
        if dist is None:
            dist = pair_clearance(batch.cable_xyz, self.geometry)[0]
        if self._keep:
            for t, row in zip(batch.t_s.tolist(), dist, strict=True):
                if self._seen % self._every == 0:
                    self.history.append((t, row.copy()))
                self._seen += 1
            if len(self.history) > HISTORY_MAX:
                self.history, self._every = self.history[::2], 2 * self._every
        pp = pairs(self.geometry)
        for k, low in enumerate(self.lows):
            f = int(np.argmin(dist[:, k]))
            if dist[f, k] < low.clearance_m:
                where = pair_clearance(batch.cable_xyz[f : f + 1], self.geometry)[1]  # where in that frame
                span, point = (int(x) for x in where[0, k])
                row = pp[k][0] * self.geometry.n_spans + span
                x = float(batch.cable_xyz[f, row, point, 0] - self.geometry.tower_top[span, 0])
                low.clearance_m, low.t_s, low.span, low.x_m = float(dist[f, k]), float(batch.t_s[f]), span, x
        return dist

    def lines(self, info: RunInfo | None = None) -> list[str]:
        """The summary's clearance lines: each pair that came within twice the smallest minimum of any pair, and
        with `info` below each the ellipse check of the pair (`ellipse_check`)."""
        if not self.lows or not math.isfinite(self.lows[0].clearance_m):
            return []
        worst = min(low.clearance_m for low in self.lows)
        checks = pair_checks(info) if info is not None else None
        out = []
        for k in sorted(range(len(self.lows)), key=lambda k: self.lows[k].clearance_m):
            low, rest = self.lows[k], self.static_m[k]
            if low.clearance_m > 2.0 * worst:
                continue
            out.append(
                f"clearance    {low.name}: {low.clearance_m:.3f} m at t = {low.t_s:.3f} s, span {low.span + 1} at "
                f"{low.x_m:.1f} m (at rest {rest:.3f} m, {100 * (1 - low.clearance_m / rest):.0f} % closer)"
            )
            if checks:
                out.append(f"ellipses     {low.name}: {check_text(checks[k])}")
        return out
