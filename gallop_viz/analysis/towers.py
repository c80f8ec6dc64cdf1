"""Tower loads (issue 20, part 6): each tower's static load and the run's peak of each component.

The frames carry `tower_load_N` (towers, 3) [N]: vertical (down +), longitudinal (+x, along the line),
transverse (+y, downwind) (`solver.model.cable.tower_loads_N`); RunInfo the static loads at rest and under
the mean wind. `TowerPeaks` folds a run's batches into the peak of each component of each tower (the value
of largest magnitude, with its sign, and its time); `TowerLoadSink` is the same as a sink (for the sweep);
`tower_lines` gives the summary's table, `write_tower_table` every tower's numbers as CSV.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from gallop_viz.analysis.clearance import ClearanceLow
from gallop_viz.analysis.galloping import FOLD_FRAMES, MAX_SPAN_LINES, WORST_SPANS
from gallop_viz.analysis.ground import GroundLow
from gallop_viz.sinks.base import FoldingSink, static_tower_loads
from solver import RunInfo
from solver.run.batch import FrameBatch

COMPONENTS = ("vertical", "longitudinal", "transverse")


class TowerPeaks:
    """The peak of each load component of each tower over the batches given to `add`: `peak` (towers, 3) the
    value of largest magnitude (signed) [N], `peak_t_s` its time (the first frame that reached it); None until a
    batch with tower loads came."""

    def __init__(self) -> None:
        self.peak: np.ndarray | None = None
        self.peak_t_s: np.ndarray | None = None

    def add(self, batch: FrameBatch) -> None:
        loads = batch.tower_load_N
        if loads is None or not len(batch):
            return
        i = np.abs(loads).argmax(axis=0)  # (towers, 3): the frame of each component's largest magnitude
        vals = np.take_along_axis(loads, i[None], axis=0)[0]
        times = np.asarray(batch.t_s)[i]
        if self.peak is None or self.peak.shape != vals.shape:
            self.peak, self.peak_t_s = vals.copy(), times
            return
        better = np.abs(vals) > np.abs(self.peak)
        self.peak[better], self.peak_t_s[better] = vals[better], times[better]

    def largest(self) -> tuple[float, float, float]:
        """The largest magnitude of each component over the towers and the run [N] (nan without tower loads)."""
        if self.peak is None:
            return (float("nan"),) * 3
        return tuple(float(x) for x in np.abs(self.peak).max(axis=0))


class TowerLoadSink(FoldingSink):
    """A sink of the tower loads' peaks (`peaks`: TowerPeaks), the lowest point above the ground (`ground`) and each
    pair of conductors' closest approach (`clearance`: ClearanceLow)."""

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.peaks = TowerPeaks()
        self.ground = GroundLow(info.geometry)  # the lowest point above the ground (sweeps take all three)
        self.clearance = ClearanceLow(info)
        self.start(FOLD_FRAMES)

    def _take(self, batch: FrameBatch) -> None:
        self.peaks.add(batch)
        self.ground.add(batch)
        self.clearance.add(batch)

    def end(self, stats, error=None) -> None:
        self._fold()


def _load(x: float) -> str:
    if np.isnan(x):
        return "?"
    text = f"{x:.1f}"
    return "0.0" if text == "-0.0" else text  # a suspension tower's longitudinal load at rest: rounding noise


def tower_lines(info: RunInfo, peaks: TowerPeaks, table_path: str | Path | None = None) -> list[str]:
    """The summary's table (13-character labels): a head line, then per tower its static load ("?" where the
    RunInfo has none for every tower) and the run's peak of each component with its time; on a line of more
    than MAX_SPAN_LINES towers the WORST_SPANS towers of the largest peak (of any component), every tower
    written to table_path when given."""
    if peaks.peak is None:
        return []
    peak, at = peaks.peak, peaks.peak_t_s
    static = static_tower_loads(info)
    if static is None or static.shape != peak.shape:  # not known for every tower: not shown
        static = np.full(peak.shape, np.nan)
    wind = "under the mean wind" if getattr(info, "static_tower_load_wind_N", ()) else "at rest"
    out = [
        f"towers       loads [N], static ({wind}) -> peak (largest magnitude, at t): vertical down +, "
        "longitudinal +x along the line, transverse +y downwind"
    ]
    order = list(range(len(static)))
    if len(order) > MAX_SPAN_LINES:
        order = sorted(np.argsort(-np.abs(peak).max(axis=1), kind="stable")[:WORST_SPANS].tolist())
    for k in order:
        parts = []
        for j, name in enumerate(COMPONENTS):
            moved = _load(peak[k, j]) != _load(static[k, j])  # a steady run's peak is its static load: no time
            when = f" (t = {at[k, j]:.2f} s)" if moved else ""
            parts.append(f"{name} {_load(static[k, j])} -> {_load(peak[k, j])}{when}")
        out.append(f"tower {k + 1:<6d} " + ", ".join(parts))
    if len(order) < len(static):
        where = "gallop run --csv PATH writes every tower to PATH.towers.csv (an existing one: --overwrite)"
        if table_path is not None:
            write_tower_table(static, peaks, table_path)
            where = f"every tower in {table_path}"
        out.append(
            f"towers       the {len(order)} of the largest peak loads of {len(static)} towers above; "
            f"{len(static) - len(order)} more: {where}"
        )
    return out


def write_tower_table(static: np.ndarray, peaks: TowerPeaks, path: str | Path) -> None:
    """Every tower's static and peak loads as CSV, one row a tower (k from 1; loads [N], times [s])."""
    names = ["tower"]
    for c in COMPONENTS:
        names += [f"static_{c}_N", f"peak_{c}_N", f"peak_{c}_t_s"]
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh, lineterminator="\n")
        out.writerow(names)
        for k in range(len(static)):
            row: list = [k + 1]
            for j in range(3):
                row += [repr(float(static[k, j])), repr(float(peaks.peak[k, j])), repr(float(peaks.peak_t_s[k, j]))]
            out.writerow(row)
