"""Sinks consume a run: `begin(info)` once, `write_batch(batch)` per batch of frames (or `write(frame)`
per frame), `end(stats)` once.

One run feeds several sinks at once through `run_batches_to_sinks`; the solver never knows who
listens. A sink that fails or is interrupted still gets `end`, so what it wrote stays valid.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from solver import Frame, RunInfo, RunStats
from solver.errors import GallopError, InputError
from solver.run.batch import OPTIONAL_FIELDS, FrameBatch
from solver.run.clearance import pair_names
from solver.run.frames import BLOCK_FIELDS, SCALARS, section_key


class OutputError(GallopError):
    """An output file could not be written (the OS's reason in the message, and what the file holds)."""


class UnwritableOutput(OutputError, InputError):
    """An output file cannot be written at all, found before the run starts (exit status 2, as bad input)."""


def os_reason(exc: OSError) -> str:
    """The OS's reason for a failed file operation, e.g. "No space left on device"."""
    return exc.strerror or os.strerror(exc.errno) if exc.errno else str(exc)


class Sink:
    """Base class; override what you need."""

    #: True for a sink that makes the sinks after it wait (a real-time pacer): from it on, the sinks of
    #: `run_batches_to_sinks` get each batch frame by frame (batches of one), so that a viewer after
    #: it shows each frame when it is due; the sinks before it get the whole batch at once.
    paces: bool = False

    def begin(self, info: RunInfo) -> None:
        pass

    def write(self, frame: Frame) -> None:
        pass

    def write_batch(self, batch: FrameBatch) -> None:
        """A batch of consecutive frames (`solver.run.batch.FrameBatch`); by default `write` per frame.
        Sinks that can take the batch's arrays at once override this."""
        for frame in batch.frames():
            self.write(frame)

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        """Called once at the end; `error` is the exception that stopped the run, if any."""

    def wait(self) -> None:
        """Return once what the sink was given is in place (its files complete). A sink that finishes
        beside the caller after `end` (the Rerun worker's) waits here; `run_batches_to_sinks` does not call it."""


CSV_COLUMNS = (
    "t_s",
    "t_star",
    "step",
    "tension_N",
    "tension_star",
    "energy",
    "energy_star",
    "slack",
    "z_min_m",
    "z_max_m",
    "max_swing_deg",
    "min_support_pull_N",
    "y_drift_star",
    # added with the out-of-plane motion and the wind (0 in a 2-D run without wind):
    "y_min_m",
    "y_max_m",
    "work_in_J",
    "damping_loss_J",
    "energy_balance_J",
    # added with the ground clearance ([line] attachment_height_m, default 30 m):
    "ground_clearance_min_m",
)

#: The twist columns of a run with [torsion] (`FrameBatch.twist_deg`, docs/torsion.md), last in a row: the largest
#: |twist| of any point of any conductor and the twist at mid-span of span 1 [deg], nose-up +.
TWIST_COLUMNS = ("twist_max_deg", "twist_mid_deg")


#: A CSV row's formats, in CSV_COLUMNS order (filled by `batch_lines`).
_ROW = "%.9g,%.9g,%d,%.9g,%.12g,%.12g,%.12g,%d,%.6g,%.6g,%.6g,%.6g,%.3g,%.6g,%.6g,%.12g,%.12g,%.6g,%.6g"


#: Columns of a frame's `scalars` (solver.run.frames.SCALARS) in CSV_COLUMNS order: the first eight, then
#: y_drift_star, work_in_J and damping_loss_J.
_CSV_NUMBERS = [SCALARS.index(name) for name in (*CSV_COLUMNS[:5], "energy_J", "energy_star", "slack")]
_CSV_LATE = [SCALARS.index(name) for name in ("y_drift_star", "work_in_J", "damping_loss_J")]

#: A line of more towers than this gets the tower columns of CSV_TOWERS_MAX towers only (`csv_towers`): each
#: tower adds three columns, ~0.25 us a number to format (3 towers +2 us a frame, 100 towers +73 us; README.md).
CSV_TOWERS_MAX = 100
TOWER_COMPONENTS = ("vertical", "longitudinal", "transverse")


def static_tower_loads(info: RunInfo) -> np.ndarray | None:
    """(towers, 3) the static tower loads [N] of a RunInfo: under the mean wind when there is wind, else at rest;
    None when it has none for every tower of the line (a recording made before tower loads existed)."""
    static = getattr(info, "static_tower_load_wind_N", ()) or getattr(info, "static_tower_load_N", ())
    if len(static) != info.n_spans + 1:
        return None
    return np.array(static, dtype=float).reshape(-1, 3)


def csv_towers(info: RunInfo) -> np.ndarray:
    """The towers (0-based, ascending) whose loads the CSV carries: none for a run from before tower loads
    existed (a RunInfo without static tower loads); every tower of a line of up to CSV_TOWERS_MAX; beyond that
    the CSV_TOWERS_MAX of the largest static load (any component; under the mean wind when there is wind; ties
    to the lower number: the dead ends and strain towers come first)."""
    if not getattr(info, "static_tower_load_N", ()):
        return np.zeros(0, dtype=np.int64)
    towers = info.n_spans + 1
    static = static_tower_loads(info)
    if towers <= CSV_TOWERS_MAX or static is None:
        return np.arange(min(towers, CSV_TOWERS_MAX))
    return np.sort(np.argsort(-np.abs(static).max(axis=1), kind="stable")[:CSV_TOWERS_MAX])


def tower_columns(towers: np.ndarray) -> list[str]:
    """The CSV's tower columns of `csv_towers`: tower_<k>_vertical_N, _longitudinal_N, _transverse_N (k from 1)."""
    return [f"tower_{k + 1}_{c}_N" for k in towers.tolist() for c in TOWER_COMPONENTS]


class BatchBuffer:
    """Gathers small batches into batches of `rows` frames, for a sink whose cost is per batch more than
    per frame (a few numpy calls over the whole batch): `add(batch)` yields what is ready to take, `flush()`
    what is held. A batch of `rows` frames or more passes through as it is; smaller ones are copied into
    one buffer (reused after each batch it yields: take what it yields before adding more)."""

    def __init__(self, rows: int = 64) -> None:
        self.rows = rows
        self._buf: list[np.ndarray | None] = []
        self._n = 0

    def add(self, batch: FrameBatch) -> Iterator[FrameBatch]:
        b, fields = len(batch), _row_fields(batch)
        fits = self._buf and all(
            (h is None) == (x is None) and (x is None or h.shape[1:] == x.shape[1:])
            for h, x in zip(self._buf, fields, strict=True)
        )
        if self._n and (self._n + b > self.rows or not fits):
            yield from self.flush()
        if b >= self.rows:
            yield batch
            return
        if not fits:
            self._buf = [None if x is None else np.empty((self.rows, *x.shape[1:])) for x in fields]
        for held, new in zip(self._buf, fields, strict=True):
            if new is not None:
                held[self._n : self._n + b] = new
        self._n += b
        if self._n == self.rows:
            yield from self.flush()

    def flush(self) -> Iterator[FrameBatch]:
        if self._n:
            n, self._n = self._n, 0
            yield FrameBatch(*(None if x is None else x[:n] for x in self._buf))


def _row_fields(batch: FrameBatch) -> list[np.ndarray | None]:
    return [getattr(batch, f.name) for f in dataclasses.fields(FrameBatch)]


def batch_lines(
    batch: FrameBatch,
    first: Frame | None = None,
    towers: np.ndarray | None = None,
    ground_z: float = math.nan,
    pairs: int = 0,
    spacers: int = 0,
    twist: bool = False,
) -> list[str]:
    """The CSV rows (CSV_COLUMNS, then each section's tension, then on a line of several conductors (`pairs` of
    them) the smallest distance of any pair and of each pair (`FrameBatch.clearance_m`; nan if none), then each of
    `spacers` interphase spacers' force (`FrameBatch.spacer_force_N`), then the loads of `towers` (`csv_towers`),
    three a tower, then with `twist` TWIST_COLUMNS (nan for a batch without them)) of the frames of a batch: the
    numbers of all its frames taken at once from its arrays, one formatting per row. energy_balance_J =
    E - E0 - W_in + D_loss (the work of the wind and the damping loss since the run's `first` frame, default the
    batch's first: the balance's residual, i.e. the scheme's error). A batch without tower loads (None) writes nan
    in their columns; ground_clearance_min_m is the lowest point's height above the ground at `ground_z` (nan when
    not given)."""
    b = len(batch)
    if not b:
        return []
    first = batch.frame(0) if first is None else first
    e0, w0, d0 = first.energy_J, first.work_in_J, first.damping_loss_J
    numbers = batch.scalars
    y, z = batch.cable_xyz[..., 1].reshape(b, -1), batch.cable_xyz[..., 2].reshape(b, -1)
    swing, pull = batch.string_swing_deg, batch.support_pull_N
    v = numbers[:, _CSV_NUMBERS]  # t_s, t_star, step, tension_N, tension_star, energy_J, energy_star, slack
    wl = numbers[:, _CSV_LATE]  # y_drift_star, work_in_J, damping_loss_J
    work, loss = wl[:, 1], wl[:, 2]
    balance = v[:, 5] - e0 - (work - w0)
    balance += loss - d0
    z_min = z.min(axis=1)
    cols = [
        *v.T,
        z_min,
        z.max(axis=1),
        np.abs(swing).max(axis=1) if swing.shape[1] else np.zeros(b),
        pull.min(axis=1) if pull.shape[1] else np.full(b, math.nan),
        wl[:, 0],
        y.min(axis=1),
        y.max(axis=1),
        work,
        loss,
        balance,
        z_min - ground_z,
    ]
    parts = [np.stack(cols, axis=1)]
    if batch.section_tension_N is not None:
        parts.append(np.asarray(batch.section_tension_N, dtype=float))
    if pairs:
        dist = batch.clearance_m
        if dist is None:
            dist = np.full((b, pairs), math.nan)
        parts.append(np.concatenate([dist.min(axis=1, keepdims=True), dist], axis=1))
    if spacers:
        force = batch.spacer_force_N
        parts.append(np.full((b, spacers), math.nan) if force is None else np.asarray(force, dtype=float))
    if towers is not None and len(towers):
        loads = batch.tower_load_N
        parts.append(np.full((b, 3 * len(towers)), math.nan) if loads is None else loads[:, towers].reshape(b, -1))
    if twist:
        parts.append(np.full((b, 2), math.nan) if batch.twist_deg is None else np.asarray(batch.twist_deg, dtype=float))
    extra = sum(p.shape[1] for p in parts[1:])
    row = _ROW + ",%.9g" * extra
    return [row % tuple(r) for r in (np.concatenate(parts, axis=1) if extra else parts[0]).tolist()]


class FoldingSink(Sink):
    """A sink that folds batches into running results with numpy, `rows` frames at a time (small batches
    gathered by a BatchBuffer): subclasses set up in `begin` (calling `start`) and implement `_take(batch)`;
    `_fold()` takes what is held before a result is read. Keeps the first and last frame and the count."""

    def start(self, rows: int) -> None:
        self.first: Frame | None = None
        self.last: Frame | None = None
        self.frames = 0
        self._buffer = BatchBuffer(rows)

    def write(self, frame: Frame) -> None:
        self.write_batch(FrameBatch.of_frames([frame]))

    def write_batch(self, batch: FrameBatch) -> None:
        b = len(batch)
        if not b:
            return
        if self.first is None:
            self.first = batch.frame(0)
        self.last = batch.frame(b - 1)
        self.frames += b
        for ready in self._buffer.add(batch):
            self._take(ready)

    def _fold(self) -> None:
        """Take the frames the buffer holds."""
        for ready in self._buffer.flush():
            self._take(ready)

    def _take(self, batch: FrameBatch) -> None:
        raise NotImplementedError


class CsvSink(Sink):
    """One row per frame; columns CSV_COLUMNS (energy in J, slack as 0/1), then one tension column per
    tension section on a line of several, then three load columns per tower (`csv_towers`), then TWIST_COLUMNS
    for a run with the twist (`RunInfo.twist`); lines end in "\\n". Rows are written and flushed once
    `flush_every` are held and at the end, so an interrupted run keeps what it computed (a killed one all but the
    rows held). The header is flushed in `begin`: a target that cannot be written (a full disk, /proc/version)
    fails before the run. A write that fails raises OutputError with the OS's reason and the number of rows on disk
    before it (`rows_written`)."""

    def __init__(self, path: str | Path, flush_every: int = 50, option: str = "--csv") -> None:
        self.path = Path(path)
        self.option = option
        if self.path.is_dir():
            raise InputError(f"{option} {self.path} is a directory, give a file name")
        if not self.path.parent.exists():
            raise InputError(f"{option} {self.path}: folder {self.path.parent} does not exist")
        self.flush_every = flush_every
        self._fh: IO[str] | None = None
        self._first: Frame | None = None
        self._lines: list[str] = []
        self._towers = np.zeros(0, dtype=np.int64)
        self._ground_z = math.nan
        self._pairs = self._spacers = 0
        self._twist = False
        self.rows_written = 0

    def begin(self, info: RunInfo) -> None:
        self._first = None
        self._lines = []
        self.rows_written = 0
        self._towers = csv_towers(info)
        self._ground_z = float(info.geometry.ground_z) if info.geometry is not None else math.nan
        extra = [f"{section_key(sec, k)}_tension_N" for k, sec in enumerate(getattr(info, "sections", ()))]
        names = pair_names(info.geometry) if info.geometry is not None else []
        self._pairs = len(names)
        if names:
            extra += ["clearance_min_m"] + [f"clearance_{p}_m" for p in names]
        self._spacers = len(getattr(info, "spacers", ()))
        extra += [f"spacer_{k + 1}_force_N" for k in range(self._spacers)]
        extra += tower_columns(self._towers)
        self._twist = bool(getattr(info, "twist", False))
        extra += list(TWIST_COLUMNS) if self._twist else []
        head = io.StringIO()
        csv.writer(head, lineterminator="\n").writerow([*CSV_COLUMNS, *extra])
        try:
            self._fh = open(self.path, "w", newline="")
            self._fh.write(head.getvalue())
            self._fh.flush()
        except OSError as exc:
            self._fail(exc, "cannot write the file", UnwritableOutput)

    def _fail(self, exc: OSError, what: str, kind: type[OutputError] = OutputError) -> None:
        """Close what is open (its held text dropped) and raise the one-line OutputError."""
        fh, self._fh, self._lines = self._fh, None, []
        if fh is not None:
            try:
                fh.close()
            except OSError:
                pass  # the same error again, flushing what could not be written
        raise kind(
            f"{self.option} {self.path}: {what}: {os_reason(exc)} ({self.rows_written} rows were written before it)"
        ) from None

    def write(self, frame: Frame) -> None:
        self.write_batch(FrameBatch.of_frames([frame]))

    def write_batch(self, batch: FrameBatch) -> None:
        if not len(batch) or self._fh is None:
            return
        if self._first is None:
            self._first = batch.frame(0)
        self._lines += batch_lines(
            batch, self._first, self._towers, self._ground_z, self._pairs, self._spacers, self._twist
        )
        if len(self._lines) >= self.flush_every:
            self._write_rows()

    def _write_rows(self) -> None:
        lines, self._lines = self._lines, []
        if lines and self._fh is not None:
            try:
                self._fh.write("\n".join(lines) + "\n")
                self._fh.flush()
            except OSError as exc:
                self._fail(exc, "writing failed")
            self.rows_written += len(lines)

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self._fh is not None:
            try:
                self._write_rows()
            finally:
                if self._fh is not None:
                    fh, self._fh = self._fh, None
                    try:
                        fh.close()
                    except OSError as exc:
                        raise OutputError(f"{self.option} {self.path}: closing failed: {os_reason(exc)}") from None


def run_batches_to_sinks(
    info: RunInfo, batches: Iterable[FrameBatch], sinks: list[Sink], stats: RunStats | None = None
) -> Iterator[FrameBatch]:
    """Feed every batch to every sink (`write_batch`), in the list's order; yields each batch after the
    sinks saw it (for progress). From the first sink that `paces` on, each frame goes through the
    sinks after it before the next.

    `end` is called on every sink that began, however the loop stops (exhausted, exception, Ctrl-C, or the
    caller closing the generator); the stopping exception is passed on and re-raised. A sink whose
    `end` fails does not keep the others from theirs; its error is raised after them (unless the
    run was already stopped by one).
    """
    paced = next((k for k, s in enumerate(sinks) if s.paces), len(sinks))
    error: BaseException | None = None
    begun: list[Sink] = []
    try:
        for s in sinks:  # a sink that cannot begin (its file unwritable) ends those begun before it
            s.begin(info)
            begun.append(s)
        for b in batches:
            for s in sinks[:paced]:
                s.write_batch(b)
            if paced < len(sinks):
                for i in range(len(b)):
                    one = b.slice(i, i + 1)
                    for s in sinks[paced:]:
                        s.write_batch(one)
            yield b
    except BaseException as exc:
        error = exc
        raise
    finally:
        failed: Exception | None = None
        for s in begun:
            try:
                s.end(stats, error)
            except Exception as exc:  # the other sinks still close their files
                failed = failed or exc
        if failed is not None and error is None:
            raise failed


def run_to_sinks(
    info: RunInfo, frames: Iterable[Frame], sinks: list[Sink], stats: RunStats | None = None
) -> Iterator[Frame]:
    """`run_batches_to_sinks` for a stream of frames, each a batch of one (a sink's `write_batch`
    gets the frame's arrays; the default `write_batch` passes the frame itself to `write`); yields each
    frame after the sinks saw it."""
    inner = run_batches_to_sinks(info, (_OneFrame.of(f) for f in frames), sinks, stats)
    for batch in inner:
        try:
            yield batch.source
        except BaseException as exc:  # thrown in here (or closed): the sinks' `end` is told what stopped the run
            inner.throw(exc)
            raise


@dataclass(frozen=True, eq=False)
class _OneFrame(FrameBatch):
    """A batch of one frame, of views of its arrays; `frame(0)` is the frame itself."""

    source: Frame | None = None

    @staticmethod
    def of(f: Frame) -> _OneFrame:
        arrays = [np.asarray(getattr(f, n))[None] for n in BLOCK_FIELDS]
        sec = [None if getattr(f, n) is None else np.asarray(getattr(f, n))[None] for n in OPTIONAL_FIELDS]
        return _OneFrame(*arrays, f.scalars[None], *sec, source=f)

    def frame(self, i: int) -> Frame:
        if i not in (0, -1):
            raise IndexError(i)
        return self.source
