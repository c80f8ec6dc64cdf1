"""Ice shedding over a run's frames (issue 20, part 5): `SheddingJumps` folds batches into each [[ice_shedding]]'s
jump; the summary's `shedding` lines take it.

Per shedding (`RunInfo.sheddings`, `solver.run.shedding_run.SheddingInfo`), over its window - from the shedding to
the next one, or to the end of the run:

- the jump: the largest rise of the shed spans above where they were just before (the last frame at or before
  t_s: the frame of the shedding's step shows the state before it), when and where;
- the peak tension of the shed spans' tension sections;
- on a line of several conductors, the smallest distance between two conductors (`FrameBatch.clearance_m`);
- the static tension before and after (`shedding.shed_static_state`: the uniform tension the running model
  settles on; with strings swung more than about 3 deg the full statics differ by more than 1 %,
  docs/ice_shedding.md section 6).
"""

from __future__ import annotations

import math

import numpy as np

from gallop_viz.sinks.base import Sink
from solver.run.batch import FrameBatch
from solver.run.clearance import pair_names
from solver.run.frames import RunInfo
from solver.run.shedding_run import SheddingInfo


class Jump:
    """One shedding's numbers so far: rise_m (its largest rise, -inf before any frame after it) at t_s, row (of the
    frames' cable), x_m (from the span's first tower); tension_N (peak after it); clearance_m (smallest pair
    distance after it, inf: none), its pair and time."""

    def __init__(self, ev: SheddingInfo, t_end_s: float) -> None:
        self.ev, self.t_end_s = ev, t_end_s
        self.before: np.ndarray | None = None  # z of the shed rows at the last frame before the shedding
        self.rise_m, self.t_s, self.row, self.x_m = -math.inf, 0.0, 0, 0.0
        self.tension_N = 0.0
        self.clearance_m, self.pair, self.clearance_t_s = math.inf, 0, 0.0


class SheddingJumps:
    """Folds batches into every shedding's `Jump` (`jumps`, in `RunInfo.sheddings` order)."""

    def __init__(self, info: RunInfo) -> None:
        self.geometry = info.geometry
        evs = []
        for e in getattr(info, "sheddings", ()):  # a recording reads them back as dicts of lists
            d = e if isinstance(e, dict) else vars(e)
            evs.append(SheddingInfo(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}))
        ends = sorted({e.t_s for e in evs}) + [math.inf]
        self.jumps = [Jump(e, ends[ends.index(e.t_s) + 1]) for e in evs]
        self.names = pair_names(info.geometry) if info.geometry.conductors else []

    def add(self, batch: FrameBatch) -> None:
        if not self.jumps or not len(batch):
            return
        t = batch.t_s
        z = batch.cable_xyz[..., 2]
        for j in self.jumps:
            rows = list(j.ev.rows)
            pre = np.flatnonzero(t <= j.ev.t_s + 1e-9)
            if pre.size:
                j.before = z[pre[-1], rows].copy()
            post = np.flatnonzero((t > j.ev.t_s + 1e-9) & (t <= j.t_end_s))
            if not post.size or j.before is None:
                continue
            rise = z[post][:, rows] - j.before  # (K, rows, points)
            f, r, p = np.unravel_index(int(np.argmax(rise)), rise.shape)
            if rise[f, r, p] > j.rise_m:
                k = rows[r]
                x0 = self.geometry.tower_top[k % self.geometry.n_spans, 0]
                j.rise_m, j.t_s, j.row = float(rise[f, r, p]), float(t[post[f]]), k
                j.x_m = float(batch.cable_xyz[post[f], k, p, 0] - x0)
            if j.ev.sections and batch.section_tension_N is not None:
                j.tension_N = max(j.tension_N, float(batch.section_tension_N[post][:, list(j.ev.sections)].max()))
            else:
                j.tension_N = max(j.tension_N, float(batch.tension_N[post].max()))
            if batch.clearance_m is not None and batch.clearance_m.size:
                c = batch.clearance_m[post]
                f, q = np.unravel_index(int(np.argmin(c)), c.shape)
                if c[f, q] < j.clearance_m:
                    j.clearance_m, j.pair, j.clearance_t_s = float(c[f, q]), int(q), float(t[post[f]])

    def lines(self, stats=None) -> list[str]:
        """One line per shedding; with the run's stats (`RunStats.sheddings`) also when it was applied (the first
        step at or after t_s) and the energy the ice took away (booked with the damping loss)."""
        done = getattr(stats, "sheddings", None) or []
        out = []
        for j in self.jumps:
            ev = j.ev
            who = f"{ev.conductor} " if ev.conductor else ""
            spans = ", ".join(str(s) for s in ev.spans)
            head = (
                f"shedding     {who}span{'s' if len(ev.spans) > 1 else ''} {spans} at t = {ev.t_s:.3f} s, "
                f"{100 * ev.fraction:g} % of the ice ({ev.shed_kg_per_m:.3f} kg/m)"
            )
            if not math.isfinite(j.rise_m):
                out.append(f"{head}: no frame after it")
                continue
            before = "/".join(f"{x:.1f}" for x in ev.static_tension_before_N)
            after = "/".join(f"{x:.1f}" for x in ev.static_tension_N)
            text = (
                f"{head}: jump {j.rise_m:.3f} m above its place before, at t = {j.t_s:.3f} s "
                f"({self.geometry.row_label(j.row)} at {j.x_m:.1f} m); peak tension {j.tension_N:.1f} N after it; "
            )
            if math.isfinite(j.clearance_m):
                name = self.names[j.pair].replace("_", "-")
                text += f"closest conductors {name} {j.clearance_m:.3f} m at t = {j.clearance_t_s:.3f} s; "
            text += f"static tension {before} -> {after} N"
            mine = [d for d in done if d[0] == ev.conductor and d[1] == ev.t_s]
            if mine:
                took = sum(d[3] for d in mine)
                text += f"; shed at t = {mine[0][2]:.4f} s, the ice took {took:.6g} J (with the damping loss)"
            out.append(text)
        return out


class SheddingSink(Sink):
    """`SheddingJumps` as a sink (the sweep's `shedding_jump_m` column): `jumps` once the run began."""

    def begin(self, info: RunInfo) -> None:
        self.folded = SheddingJumps(info)

    def write_batch(self, batch: FrameBatch) -> None:
        self.folded.add(batch)

    def jump_m(self) -> float | None:
        """The largest jump of any shedding [m] (None: no shedding, or none reached a frame after it)."""
        rises = [j.rise_m for j in self.folded.jumps if math.isfinite(j.rise_m)]
        return max(rises) if rises else None
