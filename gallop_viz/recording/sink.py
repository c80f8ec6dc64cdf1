"""McapSink: write a run to an MCAP file that Foxglove displays and `gallop replay/info/compare` read.

Format: `gallop_viz.recording.format` (topics, schemas, metadata) and recordings/README.md. The file is
written by the Foxglove SDK's MCAP writer (`foxglove.open_mcap`: chunks, CRCs, message and chunk
indexes, summary, lz4 or zstd compression, all in the SDK's compiled code); the geometry as
`foxglove.SceneUpdate` messages (`scene.GeometryMessage`), the scalars as `gallop.v2.Scalars`, both
messages of classes the protobuf runtime builds from the schemas stored in the file, which encodes them.

Cadence: scalars at every frame; geometry at a display cadence of its own, at most `geometry_hz`
frames per simulated second (GEOMETRY_HZ, 10; every frame when the frames are coarser than that), or
at every `geometry_every`-th frame when that is given; always at the last frame, so a replay ends on
the final shape. Setting a SceneUpdate's points costs ~0.25-0.5 us a point in Python (30-60 us a frame
of the thesis line, against ~7 us for its scalars: bench/mcap_bench.py), hence the cadence: 10 a
simulated second (still ~25 pictures a span's wave crossing or a galloping period) keeps a recording
of `gallop run thesis-8m` at ~30 us of CPU a frame; 30 a second cost ~50, every frame ~95.
Crash safety: the header, metadata and static scene are on disk before the first frame; the open
chunk is closed and flushed every `flush_every_s` of simulated time (FLUSH_EVERY_S, 1 s), so a SIGKILL
loses at most that much; Ctrl-C/SIGTERM and solver failures reach `end`, which writes `gallop.end` and
closes the file with its summary. A frame with non-finite values stops the run (SimulationError): the
frames before it are written, it and those after it are not.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import logging
import math
import os
import re
import sys
from datetime import UTC, datetime
from pathlib import Path

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from gallop_viz.analysis.ground import frame_clearance_m
from gallop_viz.recording import format as fmt
from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording.scene import GeometryMessage, scene_schema, static_scene
from gallop_viz.sinks.base import OutputError, Sink, UnwritableOutput, os_reason
from solver import Frame, RunInfo, RunStats, Scenario
from solver.errors import InputError, SimulationError
from solver.run.batch import OPTIONAL_FIELDS, FrameBatch
from solver.run.frames import BLOCK_FIELDS, SCALARS

#: Simulated time between two flushes of the file [s]: a kill loses at most about this much.
FLUSH_EVERY_S = 1.0
#: Geometry frames per simulated second at most (the display cadence; scalars go out every frame).
GEOMETRY_HZ = 10.0
#: Chunk compression: "lz4" (the default: files ~1.7x smaller than uncompressed), "zstd" (~20 % smaller
#: still, for ~10-20 us more CPU a frame: bench/mcap_bench.py) or None. Readers take all three.
COMPRESSIONS = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, None: None}
CHUNK_COMPRESSION: str | None = "lz4"

#: Columns of FrameBatch.scalars / Frame fields that must be finite for a frame to be written (with
#: cable_xyz, string_end_xyz and support_pull_N).
_FINITE = [SCALARS.index(name) for name in ("t_s", "tension_N", "tension_star", "energy_J")]


def stats_json(stats: RunStats | None, info: RunInfo) -> str:
    """RunStats as stored (scaled fields as the solver keeps them, plus SI copies)."""
    if stats is None:
        return "{}"
    d = {f.name: getattr(stats, f.name) for f in dataclasses.fields(stats)}
    to_s = 1.0 / info.omega_ref
    d["tension_min_N"] = max(stats.tension_min_star, 0.0) * info.T_ref_N
    d["tension_max_N"] = stats.tension_max_star * info.T_ref_N
    d["slack_intervals_s"] = [[a * to_s, b * to_s] for a, b in stats.slack_intervals_star]
    return json.dumps(d)


@functools.cache
def _versions_json() -> str:
    """fmt.versions() as JSON, looked up once per process (~7 ms: it reads the packages' metadata)."""
    return json.dumps(fmt.versions())


def _non_finite(t_s: float, step: int) -> str:
    return f"non-finite values in the frame at t = {t_s:.4g} s (step {step})"


def _finite_rows(batch: FrameBatch) -> np.ndarray:
    """(K,) bool: which frames of the batch may be written."""
    k = len(batch)
    ok = np.isfinite(batch.scalars[:, _FINITE]).all(axis=1)
    for a in (batch.cable_xyz, batch.string_end_xyz, batch.support_pull_N):
        ok &= np.isfinite(a.reshape(k, -1)).all(axis=1)
    return ok


class _SdkLog(logging.Handler):
    """Keeps the warnings and errors the Foxglove SDK logs (through Python's logging: a message it could not
    write, e.g. 'McapError(Io(Os { code: 28, ..., message: "No space left on device" }))') instead of letting
    them print, so that the sink raises one OutputError with the OS's reason. Removed by `close`."""

    LOGGERS = ("foxglove", "foxglove_py")

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.errors: list[str] = []
        self._saved = []
        for name in self.LOGGERS:
            logger = logging.getLogger(name)
            self._saved.append((logger, logger.propagate))
            logger.addHandler(self)
            logger.propagate = False

    def emit(self, record: logging.LogRecord) -> None:
        self.errors.append(record.getMessage())

    def os_reason(self) -> str | None:
        for text in self.errors:
            found = re.search(r'message: "([^"]+)"', text)
            if found:
                return found.group(1)
        return None

    def close(self) -> None:
        for logger, propagate in self._saved:
            logger.removeHandler(self)
            logger.propagate = propagate
        self._saved = []
        super().close()


class McapSink(Sink):
    """Writes one run to `path` (overwritten). `scenario`/`overrides`/`command` are stored so the run
    can be re-run. Geometry at most `geometry_hz` times per simulated second (0: every frame), or at
    every `geometry_every`-th frame when given; scalars at every frame. `compression`: see
    COMPRESSIONS."""

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario | None = None,
        overrides: dict | None = None,
        command: list[str] | None = None,
        geometry_every: int | None = None,
        geometry_hz: float = GEOMETRY_HZ,
        flush_every_s: float = FLUSH_EVERY_S,
        announce: bool = False,
        compression: str | None = CHUNK_COMPRESSION,
    ) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"--mcap {self.path} is a directory, give a file name")
        if not self.path.parent.exists():
            raise InputError(f"--mcap {self.path}: folder {self.path.parent} does not exist")
        if geometry_every is not None and geometry_every < 1:
            raise InputError(f"geometry cadence must be an integer >= 1, got {geometry_every}")
        if not geometry_hz >= 0.0:
            raise InputError(f"geometry rate must be >= 0 frames per second, got {geometry_hz}")
        if compression not in COMPRESSIONS:
            raise InputError(f"MCAP chunk compression must be one of {', '.join(map(str, COMPRESSIONS))}")
        self.scenario, self.overrides, self.command = scenario, overrides or {}, command
        self.geometry_every, self.geometry_hz = geometry_every, geometry_hz
        self.flush_every_s, self.announce, self.compression = flush_every_s, announce, compression
        #: geometry is due once a frame is this much (simulated time) after the last geometry frame
        self._geometry_dt = 1.0 / geometry_hz * (1.0 - 1e-9) if geometry_hz > 0 else 0.0
        self.writer = None
        self.frames = 0
        self.geometry_frames = 0

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self._context = foxglove.Context()
        options = MCAPWriteOptions(
            profile=fmt.PROFILE, compression=COMPRESSIONS[self.compression], compression_threads=0
        )
        self._flushed_t = -math.inf  # simulated time of the last frame surely on disk
        self.frames_flushed = 0
        try:  # the writer reports no OS reason ("I/O error from writing"): a probe of our own first
            with open(self.path, "wb") as probe:
                probe.write(b"\x89MCAP0\r\n")  # the MCAP magic, written again by the writer
        except OSError as exc:
            raise UnwritableOutput(f"--mcap {self.path}: cannot write the file: {os_reason(exc)}") from None
        self._sdk_log = _SdkLog()  # the writer's errors while logging a message: kept, not printed
        try:
            self.writer = foxglove.open_mcap(
                self.path, allow_overwrite=True, context=self._context, writer_options=options
            )
        except (OSError, RuntimeError) as exc:
            reason = self._reason(exc)
            self._sdk_log.close()
            raise UnwritableOutput(f"--mcap {self.path}: cannot write the file: {reason}") from None
        with self._writing("cannot write the file", UnwritableOutput):
            self._begin_records(info)

    def _reason(self, exc: BaseException) -> str:
        """The OS's reason for a failed write: the writer's own message names none, so a folder without
        free space is named as such."""
        if isinstance(exc, OSError):
            return os_reason(exc)
        said = self._sdk_log.os_reason() if getattr(self, "_sdk_log", None) else None
        if said:
            return said
        try:
            st = os.statvfs(self.path.parent)
            if st.f_bavail * st.f_frsize < 1 << 20:
                return os.strerror(28)  # ENOSPC: "No space left on device"
        except OSError:
            pass
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__

    @contextlib.contextmanager
    def _writing(self, what: str, kind: type[OutputError] = OutputError):
        """Turns a failed write into one OutputError (the writer dropped, no file left half-open) that
        says what the file holds."""
        try:
            yield
            if self._sdk_log.errors:  # a message the writer could not write: it said so, and goes on
                raise RuntimeError(self._sdk_log.errors[0])
        except (OSError, RuntimeError) as exc:
            reason = self._reason(exc)
            self._drop()
            if self.frames_flushed:
                held = f"frames up to t = {self._flushed_t:.4g} s ({self.frames_flushed}) were flushed to it before"
            else:
                held = "no frame was written to it"
            raise kind(f"--mcap {self.path}: {what}: {reason}; {held}") from None

    def _drop(self) -> None:
        self._sdk_log.close()
        writer, self.writer = self.writer, None
        if writer is not None:
            try:
                writer.close()
            except (OSError, RuntimeError):
                pass  # the same failure again
        for channel in (getattr(self, name, None) for name in ("_static", "_geometry", "_scalars")):
            if channel is not None:
                channel.close()

    def _begin_records(self, info: RunInfo) -> None:
        self.writer.write_metadata(
            fmt.META_RECORDING,
            {
                "format": fmt.FORMAT,
                "format_version": str(fmt.FORMAT_VERSION),
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                "versions": _versions_json(),
                "command": json.dumps(self.command if self.command is not None else sys.argv),
            },
        )
        self.writer.write_metadata(fmt.META_RUN, self._run_meta(info))
        name, encoding, data = scene_schema()
        scene = foxglove.Schema(name=name, encoding=encoding, data=data)
        name = fmt.SCALARS_SCHEMA_NAME
        scalars = foxglove.Schema(name=name, encoding="protobuf", data=mcap_scalars.schema_data(name))
        self._static, self._geometry, self._scalars = (
            foxglove.Channel(topic, schema=schema, message_encoding="protobuf", context=self._context)
            for topic, schema in ((fmt.TOPIC_STATIC, scene), (fmt.TOPIC_GEOMETRY, scene), (fmt.TOPIC_SCALARS, scalars))
        )
        self._message = mcap_scalars.scalars_class(name)
        self._scene: GeometryMessage | None = None  # made at the first frame, which gives its shape
        self._static.log(static_scene(info).encode(), log_time=0)
        self.writer.flush()
        self._geometry_t = -math.inf  # simulated time of the last frame with geometry
        self._last: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None  # ... without geometry
        self._last_t = math.nan

    def _run_meta(self, info: RunInfo) -> dict[str, str]:
        from solver.scenario import scenario_to_dict, scenario_to_toml

        info_text, geo_text = fmt.run_info_to_json(info)
        run = {"run_info": info_text, "geometry": geo_text}
        if self.geometry_every is not None:
            run["geometry_every"] = str(self.geometry_every)
        else:
            run["geometry_hz"] = repr(self.geometry_hz)
        run["overrides"] = json.dumps({k: v for k, v in self.overrides.items() if v is not None})
        if self.scenario is not None:
            run["scenario_toml"] = scenario_to_toml(self.scenario)
            run["scenario"] = json.dumps(scenario_to_dict(self.scenario))
        return run

    # -- frames --------------------------------------------------------------------------------
    def write(self, frame: Frame) -> None:
        """One frame, as a batch of one (of views of its arrays)."""
        arrays = [np.asarray(getattr(frame, name))[None] for name in BLOCK_FIELDS]
        sections = [getattr(frame, name) for name in OPTIONAL_FIELDS]
        sections = [None if x is None else np.asarray(x, dtype=float)[None] for x in sections]
        self.write_batch(FrameBatch(*arrays, frame.scalars[None], *sections))

    def write_batch(self, batch: FrameBatch) -> None:
        """The batch's frames in order (its numbers taken as rows at once). Stops at a non-finite
        frame: the frames before it are written."""
        if not len(batch) or self.writer is None:
            return
        with self._writing("writing failed"):
            self._write_batch(batch)

    def _write_batch(self, batch: FrameBatch) -> None:
        ok = _finite_rows(batch)
        good = len(batch) if ok.all() else int(np.argmin(ok))
        rows = batch.scalars[:good].tolist()
        swing, pull = batch.string_swing_deg[:good].tolist(), batch.support_pull_N[:good].tolist()
        sec_n = sec_star = None
        if batch.section_tension_N is not None:
            sec_n, sec_star = batch.section_tension_N[:good].tolist(), batch.section_tension_star[:good].tolist()
        towers = None
        if batch.tower_load_N is not None:  # one list a component (mcap_scalars.TOWERS)
            loads = batch.tower_load_N[:good]
            towers = [loads[..., j].tolist() for j in range(3)]
        ground = frame_clearance_m(batch.slice(0, good), self.info.geometry.ground_z).tolist() if good else []
        links = batch.spacer_force_N[:good].tolist() if good and batch.spacer_force_N is not None else None
        twist = batch.twist_deg[:good].tolist() if good and batch.twist_deg is not None else None
        pairs = None
        if good and batch.clearance_m is not None:
            dist = batch.clearance_m[:good]
            pairs, lows = dist.tolist(), dist.min(axis=1).tolist()
        cable, pivots, ends = batch.cable_xyz, batch.string_pivot_xyz, batch.string_end_xyz
        for i, row in enumerate(rows):
            kw = dict(zip(SCALARS, row, strict=True))
            kw["step"], kw["slack"] = int(row[0]), row[1] != 0.0
            kw["string_swing_deg"], kw["support_pull_N"] = swing[i], pull[i]
            if sec_n is not None:
                kw["section_tension_N"], kw["section_tension_star"] = sec_n[i], sec_star[i]
            if towers is not None:
                kw["tower_vertical_N"], kw["tower_longitudinal_N"], kw["tower_transverse_N"] = (c[i] for c in towers)
            kw["ground_clearance_min_m"] = ground[i]
            if pairs is not None:
                kw["clearance_m"], kw["clearance_min_m"] = pairs[i], lows[i]
            if links is not None:
                kw["spacer_force_N"] = links[i]
            if twist is not None:
                kw["twist_max_deg"], kw["twist_mid_deg"] = twist[i]
            self._put(kw, cable[i], pivots[i], ends[i])
        if self._last is not None:  # its arrays may be the solver's, filled again later: `end` writes them
            t_s, *arrays = self._last
            self._last = (t_s, *(np.array(a) for a in arrays))
        if good < len(batch):
            raise SimulationError(_non_finite(float(batch.t_s[good]), int(batch.scalars[good, 0])))

    def _put(self, kw: dict, cable: np.ndarray, pivots: np.ndarray, ends: np.ndarray) -> None:
        """One frame: its geometry when due, then its scalars (`kw`: the Scalars message's fields);
        the file flushed when `flush_every_s` of simulated time have passed since the last flush."""
        t_s = kw["t_s"]
        ns = fmt.t_ns(t_s)
        if self._geometry_due(t_s):
            self._log_geometry(t_s, cable, pivots, ends)
            self._geometry_t, self._last = t_s, None
        else:
            self._last = (t_s, cable, pivots, ends)
        self._scalars.log(self._message(**kw).SerializeToString(), log_time=ns)
        self.frames += 1
        self._last_t = t_s
        if t_s - self._flushed_t >= self.flush_every_s:
            self.writer.flush()
            self._flushed_t, self.frames_flushed = t_s, self.frames

    def _log_geometry(self, t_s: float, cable: np.ndarray, pivots: np.ndarray, ends: np.ndarray) -> None:
        if self._scene is None:
            self._scene = GeometryMessage(cable.shape[0], cable.shape[1], pivots.shape[0])
        self._geometry.log(self._scene.encode(t_s, cable, pivots, ends), log_time=fmt.t_ns(t_s))
        self.geometry_frames += 1

    def _geometry_due(self, t_s: float) -> bool:
        if self.geometry_every is not None:
            return self.frames % self.geometry_every == 0
        return t_s - self._geometry_t >= self._geometry_dt

    # -- the end -------------------------------------------------------------------------------
    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self.writer is None:
            return
        with self._writing("closing failed"):
            self._end(stats, error)
        if self.announce:
            size = self.path.stat().st_size / 1e6
            print(
                f"mcap         {self.path} ({self.frames} frames, {self.geometry_frames} with geometry, {size:.2f} MB)"
            )

    def _end(self, stats: RunStats | None, error: BaseException | None) -> None:
        try:
            if self._last is not None:  # the last frame always carries geometry
                self._log_geometry(*self._last)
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
                "last_t_s": repr(self._last_t),
                "stats": stats_json(stats, self.info),
            }
            self.writer.write_metadata(fmt.META_END, end)
        except BaseException:
            self._drop()
            raise
        writer, self.writer = self.writer, None
        writer.close()  # a failure here: `_writing` drops what is left
        self._flushed_t, self.frames_flushed = self._last_t, self.frames
        for channel in (self._static, self._geometry, self._scalars):
            channel.close()
        self._sdk_log.close()
