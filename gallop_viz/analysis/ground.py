"""The cable's lowest point above the ground over a run's frames (issue 20, part 2): `GroundLow` folds batches;
the summary's `ground` line, the sweep's `min_ground_clearance_m` and the recordings take it. The ground is
`RunInfo.geometry.ground_z` ([line] attachment_height_m below the attachment points)."""

from __future__ import annotations

import math

import numpy as np

from solver.run.batch import FrameBatch
from solver.run.frames import LineGeometry


def frame_clearance_m(batch: FrameBatch, ground_z: float) -> np.ndarray:
    """(K,) each frame's lowest cable point above the ground [m]."""
    return batch.cable_xyz[..., 2].reshape(len(batch), -1).min(axis=1) - ground_z


class GroundLow:
    """The run's lowest point above the ground: `clearance_m`, when (`t_s`), on which row of the frames' cable
    (`span`, from 0: the span on a line of one conductor; `LineGeometry.row_label` names it) and where along it
    (`x_m` from its first tower); inf until a frame is added."""

    def __init__(self, geometry: LineGeometry) -> None:
        self.geometry = geometry
        self.clearance_m, self.t_s, self.span, self.x_m = math.inf, 0.0, 0, 0.0

    def add(self, batch: FrameBatch) -> None:
        z = batch.cable_xyz[..., 2]
        flat = z.reshape(len(batch), -1)
        low = flat.argmin(axis=1)
        f = int(np.argmin(flat[np.arange(len(batch)), low]))
        k, j = divmod(int(low[f]), z.shape[-1])
        clearance = float(z[f, k, j]) - self.geometry.ground_z
        if clearance < self.clearance_m:
            x = float(batch.cable_xyz[f, k, j, 0] - self.geometry.tower_top[k % self.geometry.n_spans, 0])
            self.clearance_m, self.t_s, self.span, self.x_m = clearance, float(batch.t_s[f]), k, x
