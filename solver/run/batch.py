"""FrameBatch: K consecutive output frames of one run as a struct of arrays - the unit the solver hands
out (`Simulation.batches()`) and every sink takes (`Sink.write_batch`).

All values are SI, as in `Frame` (which stays as a per-frame view: `batch.frame(i)`, `batch.frames()`).
The frames' numbers are the columns of `scalars` (K, len(SCALARS)), in SCALARS order; the named
properties (`t_s`, `tension_N`, ...) are views of its columns.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from solver.run.frames import BLOCK_FIELDS, SCALARS, Frame

_COL = {name: i for i, name in enumerate(SCALARS)}
#: The optional per-frame arrays of a batch (None when its source has none), in field order.
OPTIONAL_FIELDS = (
    "section_tension_N", "section_tension_star", "tower_load_N", "clearance_m", "spacer_force_N", "twist_deg"
)  # fmt: skip


@dataclass(frozen=True, eq=False)
class FrameBatch:
    """cable_xyz (K, N, P, 3); string_pivot_xyz, string_end_xyz (K, S, 3); string_swing_deg,
    support_pull_N (K, S); scalars (K, len(SCALARS)); on a line of several tension sections
    section_tension_N and section_tension_star (K, sections), else None; tower_load_N (K, towers, 3) the loads
    on the towers (`Frame.tower_load_N`; None from a source that has none, such as an older recording);
    clearance_m (K, pairs) the distances between the conductors of a line of several (`Frame.clearance_m`);
    spacer_force_N (K, spacers) the interphase spacers' axial forces (`Frame.spacer_force_N`); twist_deg (K, 2) the
    twist's (largest |twist|, twist at mid-span of span 1) [deg] (`Frame.twist_deg`) of a run with [torsion]."""

    cable_xyz: np.ndarray
    string_pivot_xyz: np.ndarray
    string_end_xyz: np.ndarray
    string_swing_deg: np.ndarray
    support_pull_N: np.ndarray
    scalars: np.ndarray
    section_tension_N: np.ndarray | None = None
    section_tension_star: np.ndarray | None = None
    tower_load_N: np.ndarray | None = None
    clearance_m: np.ndarray | None = None
    spacer_force_N: np.ndarray | None = None
    twist_deg: np.ndarray | None = None

    @staticmethod
    def empty(frames: int, n_spans: int, n_points: int, n_strings: int, pivots: np.ndarray) -> FrameBatch:
        """A batch of `frames` frames to fill (the solver's), the string pivots (which never move) set."""
        return FrameBatch(
            np.empty((frames, n_spans, n_points, 3)),
            np.broadcast_to(pivots, (frames, n_strings, 3)).copy(),
            np.empty((frames, n_strings, 3)),
            np.empty((frames, n_strings)),
            np.empty((frames, n_strings)),
            np.empty((frames, len(SCALARS))),
            tower_load_N=np.empty((frames, n_spans + 1, 3)),
        )

    def __len__(self) -> int:
        return self.scalars.shape[0]

    def column(self, name: str) -> np.ndarray:
        """The (K,) column of one of SCALARS (a view)."""
        return self.scalars[:, _COL[name]]

    @property
    def step(self) -> np.ndarray:
        return self.column("step").astype(np.int64)

    @property
    def slack(self) -> np.ndarray:
        return self.column("slack") != 0.0

    t_s = property(lambda self: self.column("t_s"))
    t_star = property(lambda self: self.column("t_star"))
    tension_N = property(lambda self: self.column("tension_N"))
    tension_star = property(lambda self: self.column("tension_star"))
    energy_J = property(lambda self: self.column("energy_J"))
    energy_star = property(lambda self: self.column("energy_star"))
    y_drift_star = property(lambda self: self.column("y_drift_star"))
    work_in_J = property(lambda self: self.column("work_in_J"))
    damping_loss_J = property(lambda self: self.column("damping_loss_J"))

    @property
    def twist_max_deg(self) -> np.ndarray | None:
        """(K,) the largest |twist| of any point [deg] ([torsion] runs; None otherwise)."""
        return None if self.twist_deg is None else self.twist_deg[:, 0]

    @property
    def twist_mid_deg(self) -> np.ndarray | None:
        """(K,) the twist at mid-span of span 1 [deg] ([torsion] runs; None otherwise)."""
        return None if self.twist_deg is None else self.twist_deg[:, 1]

    def frame(self, i: int) -> Frame:
        """Frame i of the batch; its arrays are views of the batch's rows."""
        step, slack, t_s, t_star, T_N, T, E_J, E, drift, work_J, loss_J = self.scalars[i].tolist()
        sec_N = None if self.section_tension_N is None else self.section_tension_N[i]
        sec_T = None if self.section_tension_star is None else self.section_tension_star[i]
        towers = None if self.tower_load_N is None else self.tower_load_N[i]
        gaps = None if self.clearance_m is None else self.clearance_m[i]
        links = None if self.spacer_force_N is None else self.spacer_force_N[i]
        twist = None if self.twist_deg is None else self.twist_deg[i]
        return Frame(
            int(step), t_s, t_star, T_N, T, E_J, E, slack != 0.0,
            self.cable_xyz[i], self.string_pivot_xyz[i], self.string_end_xyz[i],
            self.string_swing_deg[i], self.support_pull_N[i], drift, work_J, loss_J, sec_N, sec_T, towers, gaps,
            links, twist,
        )  # fmt: skip

    def frames(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self.frame(i)

    def slice(self, start: int, stop: int) -> FrameBatch:
        """Rows start..stop-1 as a batch of views."""
        opt = [getattr(self, name) for name in OPTIONAL_FIELDS]
        return FrameBatch(
            *(getattr(self, n)[start:stop] for n in (*BLOCK_FIELDS, "scalars")),
            *(None if a is None else a[start:stop] for a in opt),
        )

    @staticmethod
    def of_frames(frames: Sequence[Frame]) -> FrameBatch:
        """The frames stacked into one batch (copies)."""
        if not frames:
            raise ValueError("a batch holds at least one frame")
        arrays = [np.stack([getattr(f, n) for f in frames]) for n in BLOCK_FIELDS]
        scalars = np.array([[float(getattr(f, n)) for n in SCALARS] for f in frames], dtype=float)
        opt = [
            None if getattr(frames[0], n) is None else np.stack([getattr(f, n) for f in frames])
            for n in OPTIONAL_FIELDS
        ]
        return FrameBatch(*arrays, scalars, *opt)


def batched(frames: Iterator[Frame], size: int = 256) -> Iterator[FrameBatch]:
    """Group a stream of frames into batches of at most `size` frames (the last may be shorter)."""
    buf: list[Frame] = []
    for f in frames:
        buf.append(f)
        if len(buf) >= size:
            yield FrameBatch.of_frames(buf)
            buf = []
    if buf:
        yield FrameBatch.of_frames(buf)
