"""McapSink: write a run to an MCAP file that Foxglove displays and `gallop replay/info/compare` read.

Format: see `mcap_format` (topics, schemas, metadata) and recordings/README.md.
Crash safety: the header, metadata and static scene are flushed before the first frame; the open
chunk is flushed every `flush_every_s` of simulated time (FLUSH_EVERY_S, 1 s), so a SIGKILL loses at
most that much; Ctrl-C/SIGTERM and solver failures reach `end`, which writes `gallop.end` and
closes the file with its index. A frame with non-finite values stops the run (SimulationError; at
once on the synchronous path, within READY_EVERY frames on the chunk thread's, which finds it) and
neither it nor a frame after it is written.
Speed: frames are held back and written `batch` at a time (and before every flush, so the crash
guarantee is unchanged): their arrays taken as the rows of their FrameBlock (no copies), then one
compiled pass (`mcap_records`) writes each frame's records straight into the open chunk of gallop's
own MCAP writer (`mcap_writer`): the geometry as the bytes the Foxglove SDK writes for
`geometry_scene` (`mcap_scene`), the scalars as protobuf `gallop.v2.Scalars` (`mcap_scalars`).
Chunks are not compressed by default (CHUNK_COMPRESSION). Uncompressed chunks are written by a
`mcap_thread.ChunkThread` beside the solver: the sink tells it where the frames' rows are (their
FrameBlocks' rows as the solver wrote them; a frame of its own arrays is copied into rows of the
sink's) and how many are ready, and that thread's compiled code, which never takes the GIL, cuts
them into the same batches, writes the records, each chunk's CRC and the chunk itself: the same
bytes as `thread=False`, which writes them here.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import json
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

import foxglove
import numpy as np
from foxglove.messages import SceneUpdate

from gallop_viz.recording import format as fmt
from gallop_viz.recording import records as mcap_records
from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording.scene import GeometryEncoder, geometry_scene, static_scene  # noqa: F401 - geometry_scene re-exported
from gallop_viz.recording.thread import SEGMENT_FIELDS, SLOT_BYTES, ChunkThread
from gallop_viz.recording.writer import COMPRESSIONS, McapWriter
from gallop_viz.sinks.base import Sink
from solver import Frame, RunInfo, RunStats, Scenario
from solver.errors import InputError, SimulationError
from solver.run.frames import BLOCK_FIELDS, FrameBlock, stacked, stacked_fields
from solver.scenario import scenario_to_dict, scenario_to_toml


def scalars_message(f: Frame) -> dict:
    """The /gallop/scalars message of a frame as a dict (what `mcap_scalars.to_dict` reads back)."""
    return {
        "step": int(f.step),
        "t_s": float(f.t_s),
        "t_star": float(f.t_star),
        "tension_N": float(f.tension_N),
        "tension_star": float(f.tension_star),
        "energy_J": float(f.energy_J),
        "energy_star": float(f.energy_star),
        "slack": bool(f.slack),
        "y_drift_star": float(f.y_drift_star),
        "string_swing_deg": np.asarray(f.string_swing_deg, dtype=float).tolist(),
        "support_pull_N": np.asarray(f.support_pull_N, dtype=float).tolist(),
        "work_in_J": float(getattr(f, "work_in_J", 0.0)),
        "damping_loss_J": float(getattr(f, "damping_loss_J", 0.0)),
        **_section_fields(f),
    }


def _section_fields(f: Frame) -> dict:
    """Lines of several tension sections: each section's tension (absent otherwise)."""
    if getattr(f, "section_tension_N", None) is None:
        return {}
    return {
        "section_tension_N": np.asarray(f.section_tension_N, dtype=float).tolist(),
        "section_tension_star": np.asarray(f.section_tension_star, dtype=float).tolist(),
    }


def stats_json(stats: RunStats | None, info: RunInfo) -> str:
    """RunStats as stored (scaled fields as the solver keeps them, plus SI copies)."""
    if stats is None:
        return "{}"
    d = {f.name: getattr(stats, f.name) for f in dataclasses.fields(stats)}  # asdict (a deep copy) as JSON
    to_s = 1.0 / info.omega_ref
    d["tension_min_N"] = max(stats.tension_min_star, 0.0) * info.T_ref_N
    d["tension_max_N"] = stats.tension_max_star * info.T_ref_N
    d["slack_intervals_s"] = [[a * to_s, b * to_s] for a, b in stats.slack_intervals_star]
    return json.dumps(d)


def _values(frames: list[Frame]) -> np.ndarray:
    """(B, 11): step, slack, then mcap_scalars.DOUBLES + DOUBLES_LATE of each frame: their
    `frames.SCALARS`, the rows of their FrameBlocks where they are some."""
    return stacked(frames, "scalars")


def _non_finite(f: Frame) -> str:
    return f"non-finite values in the frame at t = {f.t_s:.4g} s (step {f.step})"


#: frames between two counts of the frames ready to the chunk thread (and looks at what it found); a
#: frame that ends a flush interval is counted at once, so a kill still loses at most about a second
READY_EVERY = 8

#: rows of the sink's own FrameBlocks, which hold the frames that are no block's rows (chunk thread)
STAGING_ROWS = 64

#: Simulated time between two flushes of the file [s] (issue 5: a kill loses at most about a second).
FLUSH_EVERY_S = 1.0

#: Chunk compression of the files written: None (the default: compressing costs more than writing
#: the bytes), "lz4" (files ~40 % smaller, ~8 us more per thesis frame) or "zstd" (~55 % smaller,
#: ~35 us more; bench/sinks_bench.py). Readers (gallop, Foxglove, mcap) read all three.
CHUNK_COMPRESSION: str | None = None


@functools.cache
def _scene_schema() -> foxglove.Schema:
    """foxglove.SceneUpdate's schema (name, encoding, FileDescriptorSet), as the SDK declares it."""
    return SceneUpdate.get_schema()


@functools.cache
def _versions_json() -> str:
    """fmt.versions() as JSON, looked up once per process (~7 ms: it reads the packages' metadata)."""
    return json.dumps(fmt.versions())


class McapSink(Sink):
    """Writes one run to `path` (overwritten). `scenario`/`overrides` are stored so the run can be
    re-run; geometry goes out every `geometry_every`-th frame (and at the last one), scalars at
    every frame. `batch`: frames logged together (file order and bytes as if logged one by one; at
    most SLOT_BYTES of frames, 1 MB, what a ChunkThread batch holds). `thread`: uncompressed chunks
    written by a ChunkThread, which cuts the same batches (False: all on the caller's thread, the
    reference path)."""

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario | None = None,
        overrides: dict | None = None,
        command: list[str] | None = None,
        geometry_every: int = 1,
        flush_every_s: float = FLUSH_EVERY_S,
        announce: bool = False,
        batch: int = 64,
        compression: str | None = CHUNK_COMPRESSION,
        thread: bool = True,
    ) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"--mcap {self.path} is a directory, give a file name")
        if not self.path.parent.exists():
            raise InputError(f"--mcap {self.path}: folder {self.path.parent} does not exist")
        if geometry_every < 1:
            raise InputError(f"geometry cadence must be an integer >= 1, got {geometry_every}")
        self.scenario, self.overrides, self.command = scenario, overrides or {}, command
        self.geometry_every, self.flush_every_s, self.announce = geometry_every, flush_every_s, announce
        self.batch = batch
        if compression not in COMPRESSIONS:
            raise InputError(f"MCAP chunk compression must be one of {', '.join(map(str, COMPRESSIONS))}")
        self.compression = compression
        #: uncompressed chunks are written by a ChunkThread (`mcap_thread`) beside the solver
        self.threaded = thread and compression is None
        self.writer = None
        self.frames = 0
        self.geometry_frames = 0

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.writer = McapWriter(self.path, profile=fmt.PROFILE, compression=self.compression)
        self.writer.add_metadata(
            fmt.META_RECORDING,
            {
                "format": fmt.FORMAT,
                "format_version": str(fmt.FORMAT_VERSION),
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                "versions": _versions_json(),
                "command": json.dumps(self.command if self.command is not None else sys.argv),
            },
        )
        info_text, geo_text = fmt.run_info_to_json(info)
        run = {"run_info": info_text, "geometry": geo_text, "geometry_every": str(self.geometry_every)}
        run["overrides"] = json.dumps({k: v for k, v in self.overrides.items() if v is not None})
        if self.scenario is not None:
            run["scenario_toml"] = scenario_to_toml(self.scenario)
            run["scenario"] = json.dumps(scenario_to_dict(self.scenario))
        self.writer.add_metadata(fmt.META_RUN, run)
        scene = _scene_schema()
        scene_id = self.writer.add_schema(scene.name, scene.encoding, scene.data)
        name = fmt.SCALARS_SCHEMA_NAME
        scalars_id = self.writer.add_schema(name, "protobuf", mcap_scalars.schema_data(name))
        self.static = self.writer.add_channel(fmt.TOPIC_STATIC, "protobuf", scene_id)
        self.geometry = self.writer.add_channel(fmt.TOPIC_GEOMETRY, "protobuf", scene_id)
        self.scalars = self.writer.add_channel(fmt.TOPIC_SCALARS, "protobuf", scalars_id)
        self._encoder = GeometryEncoder(info.n_spans)
        self._pending: list[Frame] = []
        self.writer.add_message(self.static, 0, static_scene(info).encode())
        self.writer.flush()
        self._flushed_t = 0.0
        self._last: Frame | None = None
        self._last_has_geometry = False
        self._thread: ChunkThread | None = None
        self._failed = False

    def _setup(self, frame: Frame) -> None:
        """At the first frame: batches cut to what a ChunkThread batch holds (both paths, so they cut
        the file into the same chunks), and the thread started."""
        n_sec = 0 if frame.section_tension_N is None else len(frame.section_tension_N)
        n_spans, n_pts = frame.cable_xyz.shape[:2]
        n_str = frame.string_end_xyz.shape[0]
        per = 11 + frame.cable_xyz.size + 8 * n_str + 2 * n_sec
        self.batch = max(1, min(self.batch, SLOT_BYTES // (8 * per)))
        if not self.threaded:
            return
        consts, bounds = self._encoder.layout(n_spans, n_str)
        per_bytes = mcap_records.batch_bound(1, consts, frame.cable_xyz[None].shape, n_str, n_sec)
        ids = (self.geometry, self.scalars)
        shape = (n_spans, n_pts, n_str, n_sec)
        every = self.geometry_every
        self._thread = ChunkThread(
            self.writer, shape, every, ids, per_bytes, self.batch, self.flush_every_s, consts, bounds
        )
        #: the segments posted to the thread and not done: (its number, first frame, block, first row,
        #: section tensions), kept (with their rows) until the thread is through with them
        self._segments: collections.deque[tuple[int, int, FrameBlock, int, np.ndarray]] = collections.deque()
        self._seg_block: FrameBlock | None = None
        self._seg_row = self._seg_r0 = 0
        self._sections = np.zeros((0, 2, n_sec))
        self._n_sec = n_sec
        self._staging: FrameBlock | None = None
        self._staged = 0
        self._ready_at = READY_EVERY

    def _flush(self) -> None:
        self.writer.flush()

    def write(self, frame: Frame) -> None:
        thread = self._thread
        if thread is not None:  # the chunk thread's frame (its finiteness checked there: `mcap_records`)
            row = frame.block_row
            if row is not None and row[0] is self._seg_block and row[1] == self._seg_row and not self._n_sec:
                self._seg_row += 1  # the next row of the segment the thread is reading
            else:
                self._stream(frame)
            n = self.frames = self.frames + 1
            flush = frame.t_s - self._flushed_t >= self.flush_every_s  # the thread's rule: it flushes here
            if flush:
                self._flushed_t = frame.t_s
            if flush or n >= self._ready_at:  # a flush's frame at once, however long the next one takes
                self._ready_at = n + READY_EVERY
                thread.ready(n)
                self._look(thread)
            return
        # the time, tension and energy here; the arrays of the frames held back when they are logged
        if not math.isfinite(frame.t_s + frame.tension_N + frame.tension_star + frame.energy_J):
            self._write_pending()
            raise SimulationError(_non_finite(frame))
        if self.frames == 0:
            self._setup(frame)
            if self._thread is not None:
                self.write(frame)
                return
        self._pending.append(frame)
        self.frames += 1
        if frame.t_s - self._flushed_t >= self.flush_every_s:
            self._write_pending()
            self._flush()
            self._flushed_t = frame.t_s
        elif len(self._pending) >= self.batch:
            self._write_pending()

    # -- the chunk thread's frames --------------------------------------------------------------
    def _stream(self, frame: Frame) -> None:
        """A frame that is not the next row of the segment the thread reads: a new segment (of its
        block's rows, or of the sink's own rows that it is copied into), its section tensions kept."""
        block_row = frame.block_row
        if block_row is None:  # a frame of its own arrays (the numpy path, a replaced frame)
            block_row = self._stage(frame)
        block, row = block_row
        if block is not self._seg_block or row != self._seg_row:
            self._segment(block, row)
        if self._n_sec:
            self._sections[row - self._seg_r0] = frame.section_tension_N, frame.section_tension_star
        self._seg_row = row + 1

    def _stage(self, frame: Frame) -> tuple[FrameBlock, int]:
        """The frame copied into the next row of the sink's own FrameBlock."""
        block, row = self._staging, self._staged
        if block is None or row == block.rows:
            n_spans, n_pts = frame.cable_xyz.shape[:2]
            block, row = FrameBlock.empty(STAGING_ROWS, n_spans, n_pts, frame.string_end_xyz.shape[0]), 0
            self._staging = block
        for name in BLOCK_FIELDS:
            getattr(block, name)[row] = getattr(frame, name)
        block.scalars[row] = frame.scalars
        self._staged = row + 1
        return block, row

    def _segment(self, block: FrameBlock, row: int) -> None:
        """Post frames self.frames, ... as block's rows from `row` on (a new segment)."""
        thread = self._thread
        while self._segments and self._segments[0][0] < thread.done:
            self._segments.popleft()  # the thread is through with their rows
        sections = np.zeros((block.rows - row, 2, self._n_sec))
        arrays = tuple(getattr(block, name) for name in SEGMENT_FIELDS) + (sections,)
        if not thread.segment(self.frames, row, arrays):  # the thread halted
            self._look(thread)
            raise SimulationError("the MCAP chunk thread stopped writing")
        self._segments.append((thread.posted - 1, self.frames, block, row, sections))
        self._seg_block, self._seg_r0, self._sections = block, row, sections

    def _frame_at(self, i: int) -> Frame:
        """Frame i of the run from the segments not done (its rows, with its numbers)."""
        for _, first, block, row, _ in reversed(self._segments):
            if first <= i:
                return Frame.of_row(block, row + i - first)
        raise AssertionError(f"frame {i} is in no segment held")

    def _look(self, thread: ChunkThread) -> None:
        """Raise what the thread found: a non-finite frame (the run stops there: SimulationError),
        a failed write (OSError), its own failure."""
        thread.check()
        bad = thread.bad
        if bad >= 0 and not self._failed:
            self._failed = True
            self.frames = bad
            raise SimulationError(_non_finite(self._frame_at(bad)))

    def _write_pending(self) -> None:
        """Log the frames held back, in the order (and with the bytes) of logging each as it came:
        its geometry (if it has some), then its scalars. The frames' arrays are taken as their blocks'
        rows (`stacked_fields`) and written as records by one compiled pass (`mcap_records`), which stops at
        a frame with non-finite values: it and those after it are not written (SimulationError)."""
        pending, self._pending = self._pending, []
        if not pending:
            return
        b = len(pending)
        first = self.frames - b  # index of pending[0] in the run
        cable, pivots, ends, swing, pull, values = stacked_fields(pending, (*BLOCK_FIELDS, "scalars"))  # _values
        sections = None
        if pending[0].section_tension_N is not None:
            sections = np.stack([np.stack([f.section_tension_N, f.section_tension_star]) for f in pending])
        if self.geometry_every == 1:
            geo = np.ones(b, dtype=bool)
        else:
            geo = (first + np.arange(b)) % self.geometry_every == 0
        ns = fmt.t_ns_array(values[:, 2])
        consts, bounds = self._encoder.layout(cable.shape[1], pivots.shape[1])
        n_sec = 0 if sections is None else sections.shape[2]
        buf, o = self.writer.reserve(mcap_records.batch_bound(b, consts, cable.shape, pivots.shape[1], n_sec))
        ids, seq = (self.geometry, self.scalars), self.writer.sequence
        end, channels, times, offsets, bad = mcap_records.write_frames(
            buf, o, geo, ns, values, cable, pivots, ends, swing, pull, sections, consts, bounds, ids, seq
        )
        self.writer.commit(end, channels, times, offsets, ordered=True)  # the frames come in time order
        self._written(first, pending, b if bad < 0 else bad)

    def _written(self, first: int, frames: list[Frame], done: int) -> None:
        """frames[:done] (the run's frames first, first + 1, ...) are in the file; a frame after them
        was not finite (done < len(frames)): the run stops with that error."""
        every = self.geometry_every
        self.geometry_frames += done if every == 1 else len(range(-first % every, done, every))
        if done:
            self._last, self._last_has_geometry = frames[done - 1], (first + done - 1) % every == 0
        if done < len(frames):
            self.frames = first + done
            self._failed = True
            raise SimulationError(_non_finite(frames[done]))

    def _stop_thread(self) -> None:
        """Stop the thread (the file back to the writer) and account for the frames it wrote."""
        thread, self._thread = self._thread, None
        if thread is None:
            return
        # with geometry at every frame, no message follows in the open chunk (see `end`): the
        # thread writes it; otherwise the writer gets it back open, as the synchronous path has it
        try:
            thread.stop(self.frames, close=self.geometry_every == 1)
            bad = thread.bad
            done = self.frames if bad < 0 else min(bad, self.frames)
            every = self.geometry_every
            self.geometry_frames = (done + every - 1) // every
            if done:
                self._last, self._last_has_geometry = self._frame_at(done - 1), (done - 1) % every == 0
            self._look(thread)
        finally:
            self._segments.clear()

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self.writer is None:
            return
        late = None
        try:
            try:
                self._write_pending()
            except SimulationError as exc:  # a frame held back was not finite: the run failed there
                late = exc
            finally:
                try:
                    self._stop_thread()
                except SimulationError as exc:
                    late = late or exc
            error = error or late
            if self._last is not None and not self._last_has_geometry:
                # the last frame always carries geometry, so a replay ends on the final shape
                self.writer.add_message(self.geometry, fmt.t_ns(self._last.t_s), self._encoder.encode(self._last))
                self.geometry_frames += 1
            if error is None:
                status, message = "complete", ""
            elif isinstance(error, KeyboardInterrupt):
                status, message = "interrupted", "interrupted (Ctrl-C or SIGTERM)"
            else:
                status, message = "failed", str(error) or type(error).__name__
            end = {
                "status": status,
                "error": message,
                "frames": str(self.frames),
                "geometry_frames": str(self.geometry_frames),
                "last_t_s": repr(self._last.t_s) if self._last is not None else "nan",
                "stats": stats_json(stats, self.info),
            }
            self.writer.add_metadata(fmt.META_END, end)
        finally:
            self.writer.close()
            self.writer = None
        if late is not None and late is error:  # the run ended without an error but failed here
            raise late
        if self.announce:
            size = self.path.stat().st_size / 1e6
            print(
                f"mcap         {self.path} ({self.frames} frames, {self.geometry_frames} with geometry, {size:.2f} MB)"
            )
