"""McapSink: write a run to an MCAP file that Foxglove displays and `gallop replay/info/compare` read.

Format: see `mcap_format` (topics, schemas, metadata) and recordings/README.md.
Crash safety: the header, metadata and static scene are flushed before the first frame; the open
chunk is flushed every `flush_every_s` of simulated time (0.5 s by default), so a SIGKILL loses at
most that much; Ctrl-C/SIGTERM and solver failures reach `end`, which writes `gallop.end` and
closes the file with its index. A frame with non-finite values stops the run (SimulationError)
and is not written.
Speed: frames are held back and logged `batch` at a time (and before every flush, so the crash
guarantee is unchanged); the geometry is written as protobuf bytes by `GeometryEncoder` (the bytes
the Foxglove SDK would write for `geometry_scene`, by a compiled pass over the batch), the scalars
by one text formatting per frame (`scalars_json_many`, the bytes of json.dumps); chunks are lz4
(CHUNK_COMPRESSION: ~half zstd's time for files ~1/3 larger).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

import foxglove
import numpy as np
from foxglove.channels import SceneUpdateChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import (
    Color,
    CubePrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)
from numba import njit

from solver import Frame, RunInfo, RunStats, Scenario
from solver.errors import InputError, SimulationError
from solver.scenario import scenario_to_dict, scenario_to_toml

from . import mcap_format as fmt
from .sinks import Sink

FRAME_ID = "line"
CABLE_RGBA = (0.15, 0.3, 0.75, 1.0)
STRING_RGBA = (0.95, 0.55, 0.1, 1.0)
TOWER_RGBA = (0.45, 0.45, 0.45, 1.0)
GROUND_RGBA = (0.4, 0.6, 0.3, 0.35)


def _color(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _points(xyz: np.ndarray) -> list[Point3]:
    return [Point3(x=x, y=y, z=z) for x, y, z in np.asarray(xyz, dtype=float).reshape(-1, 3).tolist()]


def _stamp(t_s: float) -> Timestamp:
    ns = fmt.t_ns(t_s)
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def _line(kind: LinePrimitiveLineType, xyz: np.ndarray, rgba, thickness: float) -> LinePrimitive:
    return LinePrimitive(type=kind, thickness=thickness, scale_invariant=True, points=_points(xyz), color=_color(rgba))


def static_scene(info: RunInfo) -> SceneUpdate:
    """Towers (base -> top), cross-arms and a ground slab, logged once at t = 0."""
    g = info.geometry
    towers = np.stack([g.tower_base, g.tower_top], axis=1)
    length = info.n_spans * info.span_m
    ground = CubePrimitive(
        pose=Pose(position=Vector3(x=length / 2, y=0.0, z=g.ground_z), orientation=Quaternion(x=0, y=0, z=0, w=1)),
        size=Vector3(x=length + 40.0, y=60.0, z=0.05),
        color=_color(GROUND_RGBA),
    )
    entity = SceneEntity(
        timestamp=_stamp(0.0),
        frame_id=FRAME_ID,
        id="towers",
        lines=[
            _line(LinePrimitiveLineType.LineList, towers, TOWER_RGBA, 3.0),
            _line(LinePrimitiveLineType.LineList, g.cross_arms, TOWER_RGBA, 2.0),
        ],
        cubes=[ground],
    )
    return SceneUpdate(entities=[entity])


def geometry_scene(frame: Frame) -> SceneUpdate:
    """One LineStrip entity per span (`cable/span_K`, K from 1) and the strings as a LineList.
    (The reference for `GeometryEncoder`, which writes the same bytes without building messages.)"""
    stamp = _stamp(frame.t_s)
    entities = [
        SceneEntity(
            timestamp=stamp,
            frame_id=FRAME_ID,
            id=f"cable/span_{k + 1}",
            lines=[_line(LinePrimitiveLineType.LineStrip, span, CABLE_RGBA, 2.0)],
        )
        for k, span in enumerate(frame.cable_xyz)
    ]
    if len(frame.string_pivot_xyz):
        pairs = np.stack([frame.string_pivot_xyz, frame.string_end_xyz], axis=1)
        entities.append(
            SceneEntity(
                timestamp=stamp,
                frame_id=FRAME_ID,
                id="strings",
                lines=[_line(LinePrimitiveLineType.LineList, pairs, STRING_RGBA, 3.0)],
            )
        )
    return SceneUpdate(entities=entities)


# -- protobuf wire format of the geometry, written by a compiled pass ------------------------------
# Building foxglove message objects costs ~1 us per point; the wire bytes of a `SceneUpdate` are
# simple enough to write directly: proto3 (default values are left out: a coordinate of 0.0 or
# -0.0, a zero timestamp field), fields in number order, as the SDK's encoder (prost) writes them.
# tests/test_sink_batching.py checks the bytes against `geometry_scene(frame).encode()`.


@functools.lru_cache(maxsize=4096)
def _varint(n: int) -> bytes:
    n &= (1 << 64) - 1
    out = bytearray()
    while n >= 0x80:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _field(number: int, payload: bytes) -> bytes:
    """A length-delimited field (wire type 2)."""
    return _varint(number << 3 | 2) + _varint(len(payload)) + payload


def _double(number: int, x: float) -> bytes:
    return (_varint(number << 3 | 1) + np.array([x], dtype="<f8").tobytes()) if x != 0.0 else b""


def _color_pb(rgba: tuple[float, float, float, float]) -> bytes:
    return b"".join(_double(i + 1, c) for i, c in enumerate(rgba))


class GeometryEncoder:
    """`geometry_scene(frame).encode()` for many frames at once, without message objects: the
    constant parts (entity ids, line type, thickness, colour) are encoded once, the points and time
    stamps of all the frames by one compiled pass (`_encode_scenes`)."""

    def __init__(self, n_spans: int) -> None:
        cable = self._line_parts(LinePrimitiveLineType.LineStrip, CABLE_RGBA, 2.0)
        string = self._line_parts(LinePrimitiveLineType.LineList, STRING_RGBA, 3.0)
        heads = [_field(2, FRAME_ID.encode()) + _field(3, f"cable/span_{k + 1}".encode()) for k in range(n_spans)]
        self._parts = [(head, *cable) for head in heads] + [
            (_field(2, FRAME_ID.encode()) + _field(3, b"strings"), *string)
        ]

    @staticmethod
    def _line_parts(kind: LinePrimitiveLineType, rgba, thickness: float) -> tuple[bytes, bytes]:
        """(what comes before the points, what comes after) in a LinePrimitive."""
        head = (b"\x08" + _varint(int(kind)) if int(kind) else b"") + _double(3, thickness) + b"\x20\x01"
        return head, _field(6, _color_pb(rgba))

    def encode(self, frame: Frame) -> bytes:
        return self.encode_many([frame])[0]

    def encode_many(self, frames: list[Frame]) -> list[bytes]:
        if not frames:
            return []
        b = len(frames)
        n_spans, n_pts = frames[0].cable_xyz.shape[:2]
        n_str = len(frames[0].string_pivot_xyz)
        stops, consts, bounds = self._layout(n_spans, n_pts, n_str)
        cable = n_spans * n_pts
        points = np.empty((b, cable + 2 * n_str, 3))  # each frame: the spans' points, then pivot, end, pivot, ...
        for j, f in enumerate(frames):
            points[j, :cable] = f.cable_xyz.reshape(cable, 3)
            if n_str:
                points[j, cable::2] = f.string_pivot_xyz
                points[j, cable + 1 :: 2] = f.string_end_xyz
        stamps = np.array([divmod(fmt.t_ns(f.t_s), 1_000_000_000) for f in frames], dtype=np.int64).reshape(b, 2)
        per_frame = len(consts) + len(stops) * 64 + points.shape[1] * 29  # a bound on a frame's bytes
        out = np.empty(b * per_frame, dtype=np.uint8)
        ends = np.empty(b, dtype=np.int64)
        _encode_scenes(points.view(np.uint64), stamps, stops, consts, bounds, out, ends)
        data = out.tobytes()
        starts = [0, *ends[:-1].tolist()]
        return [data[i:j] for i, j in zip(starts, ends.tolist(), strict=True)]

    @functools.lru_cache(maxsize=8)  # noqa: B019 - a handful of shapes per encoder
    def _layout(self, n_spans: int, n_pts: int, n_str: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(each part's end in a frame's points, the parts' constant bytes, their bounds) for `_encode_scenes`."""
        parts = self._parts[:n_spans] + (self._parts[-1:] if n_str else [])
        stops = [n_pts * (k + 1) for k in range(n_spans)] + ([n_pts * n_spans + 2 * n_str] if n_str else [])
        consts = np.frombuffer(b"".join(piece for part in parts for piece in part), np.uint8)
        bounds = np.cumsum([0] + [len(piece) for part in parts for piece in part]).astype(np.int64)
        return np.array(stops, dtype=np.int64), consts, bounds


@njit(cache=True)
def _put_varint(out, o, n):  # pragma: no cover - compiled
    """Write n (as unsigned 64-bit) as a protobuf varint at out[o]; the index after it."""
    u = np.uint64(n)
    while u >= np.uint64(0x80):
        out[o] = np.uint8((u & np.uint64(0x7F)) | np.uint64(0x80))
        u = u >> np.uint64(7)
        o += 1
    out[o] = np.uint8(u)
    return o + 1


@njit(cache=True)
def _varint_len(n):  # pragma: no cover - compiled
    u = np.uint64(n)
    k = 1
    while u >= np.uint64(0x80):
        u = u >> np.uint64(7)
        k += 1
    return k


@njit(cache=True)
def _encode_scenes(bits, stamps, stops, consts, bounds, out, ends):  # pragma: no cover - compiled
    """The SceneUpdate bytes of B frames back to back in `out`, frame j ending at ends[j].

    bits (B, Q, 3): the points' float64 bits, part k's points being stops[k - 1]:stops[k];
    stamps (B, 2): seconds, nanoseconds; consts[bounds[3k]:bounds[3k + 3]]: part k's entity head
    (frame id and id fields), the LinePrimitive's fields before its points and after them. A point
    is a `points` field (key 0x2a, one length byte) holding x, y, z (keys 0x09, 0x11, 0x19 + 8
    little-endian bytes), a coordinate of 0.0 or -0.0 left out, as proto3 and the SDK do."""
    B, Q, _ = bits.shape
    sign = np.uint64(0x7FFFFFFFFFFFFFFF)
    o = 0
    for f in range(B):
        sec, nsec = stamps[f, 0], stamps[f, 1]
        stamp_len = 0
        if sec != 0:
            stamp_len += 1 + _varint_len(sec)
        if nsec != 0:
            stamp_len += 1 + _varint_len(nsec)
        start = 0
        for k in range(stops.shape[0]):
            stop = stops[k]
            n_bytes = 0
            for q in range(start, stop):
                n_bytes += 2
                for c in range(3):
                    if bits[f, q, c] & sign:
                        n_bytes += 9
            h0, h1, p1, s1 = bounds[3 * k], bounds[3 * k + 1], bounds[3 * k + 2], bounds[3 * k + 3]
            line_len = (p1 - h1) + n_bytes + (s1 - p1)
            stamp_field = 1 + _varint_len(stamp_len) + stamp_len
            entity_len = stamp_field + (h1 - h0) + 1 + _varint_len(line_len) + line_len
            out[o] = 0x12
            o = _put_varint(out, o + 1, entity_len)
            out[o] = 0x0A
            o = _put_varint(out, o + 1, stamp_len)
            if sec != 0:
                out[o] = 0x08
                o = _put_varint(out, o + 1, sec)
            if nsec != 0:
                out[o] = 0x10
                o = _put_varint(out, o + 1, nsec)
            for i in range(h0, h1):
                out[o] = consts[i]
                o += 1
            out[o] = 0x5A
            o = _put_varint(out, o + 1, line_len)
            for i in range(h1, p1):
                out[o] = consts[i]
                o += 1
            for q in range(start, stop):
                size = o
                out[o] = 0x2A
                o += 2
                for c in range(3):
                    u = bits[f, q, c]
                    if u & sign:
                        out[o] = 0x09 + 8 * c
                        for i in range(8):
                            out[o + 1 + i] = np.uint8((u >> np.uint64(8 * i)) & np.uint64(0xFF))
                        o += 9
                out[size + 1] = o - size - 2
            for i in range(p1, s1):
                out[o] = consts[i]
                o += 1
            start = stop
        ends[f] = o


def scalars_message(f: Frame) -> dict:
    """The /gallop/scalars message of a frame (schema fmt.SCALARS_SCHEMA)."""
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


#: `json.dumps(scalars_message(f))` of a frame whose values are all finite (json writes floats by
#: repr, lists of floats as repr does, with ", " and ": "), filled in by `scalars_json_many`.
_SCALARS_TEXT = (
    '{"step": %d, "t_s": %r, "t_star": %r, "tension_N": %r, "tension_star": %r, "energy_J": %r, '
    '"energy_star": %r, "slack": %s, "y_drift_star": %r, "string_swing_deg": %s, "support_pull_N": %s, '
    '"work_in_J": %r, "damping_loss_J": %r'
)
_SECTIONS_TEXT = ', "section_tension_N": %s, "section_tension_star": %s'


def scalars_json_many(frames: list[Frame]) -> list[bytes]:
    """`json.dumps(scalars_message(f)).encode()` for each frame, by one text formatting per frame
    (a frame with a non-finite value, whose repr is not JSON, goes through json.dumps)."""
    out = []
    for f in frames:
        text = _SCALARS_TEXT % (
            int(f.step),
            float(f.t_s),
            float(f.t_star),
            float(f.tension_N),
            float(f.tension_star),
            float(f.energy_J),
            float(f.energy_star),
            "true" if f.slack else "false",
            float(f.y_drift_star),
            repr(np.asarray(f.string_swing_deg, dtype=float).tolist()),
            repr(np.asarray(f.support_pull_N, dtype=float).tolist()),
            float(getattr(f, "work_in_J", 0.0)),
            float(getattr(f, "damping_loss_J", 0.0)),
        )
        if getattr(f, "section_tension_N", None) is not None:
            text += _SECTIONS_TEXT % (
                repr(np.asarray(f.section_tension_N, dtype=float).tolist()),
                repr(np.asarray(f.section_tension_star, dtype=float).tolist()),
            )
        if "nan" in text or "inf" in text:  # no key has these letters; a value does when not finite
            out.append(json.dumps(scalars_message(f)).encode())
        else:
            out.append((text + "}").encode())
    return out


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
    d = dataclasses.asdict(stats)
    to_s = 1.0 / info.omega_ref
    d["tension_min_N"] = max(stats.tension_min_star, 0.0) * info.T_ref_N
    d["tension_max_N"] = stats.tension_max_star * info.T_ref_N
    d["slack_intervals_s"] = [[a * to_s, b * to_s] for a, b in stats.slack_intervals_star]
    return json.dumps(d)


def _finite(f: Frame) -> bool:
    """All of the frame's checked values are finite (a sum is: NaN and infinities propagate; a sum
    that overflows falls back to the values one by one)."""
    total = f.t_s + f.tension_N + f.tension_star + f.energy_J
    total += f.cable_xyz.sum() + f.string_end_xyz.sum() + f.support_pull_N.sum()
    return math.isfinite(total) or _finite_each(f)


def _finite_each(f: Frame) -> bool:
    return (
        math.isfinite(f.t_s)
        and math.isfinite(f.tension_N)
        and math.isfinite(f.tension_star)
        and math.isfinite(f.energy_J)
        and bool(np.isfinite(f.cable_xyz).all())
        and bool(np.isfinite(f.string_end_xyz).all())
        and bool(np.isfinite(f.support_pull_N).all())
    )


#: Chunk compression of the files written: "zstd" (smallest), "lz4" (~1/3 larger, ~half the
#: writer's time: bench/sinks_bench.py) or None. Readers (gallop, Foxglove, mcap) read all three.
CHUNK_COMPRESSION: str | None = "lz4"
_COMPRESSION = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, None: None}


@functools.cache
def _versions_json() -> str:
    """fmt.versions() as JSON, looked up once per process (~7 ms: it reads the packages' metadata)."""
    return json.dumps(fmt.versions())


class McapSink(Sink):
    """Writes one run to `path` (overwritten). `scenario`/`overrides` are stored so the run can be
    re-run; geometry goes out every `geometry_every`-th frame (and at the last one), scalars at
    every frame. `batch`: frames held back before they are logged together (file order and bytes
    as if logged one by one)."""

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario | None = None,
        overrides: dict | None = None,
        command: list[str] | None = None,
        geometry_every: int = 1,
        flush_every_s: float = 0.5,
        announce: bool = False,
        batch: int = 64,
        compression: str | None = CHUNK_COMPRESSION,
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
        if compression not in _COMPRESSION:
            raise InputError(f"MCAP chunk compression must be one of {', '.join(map(str, _COMPRESSION))}")
        self.compression = compression
        self.writer = None
        self.frames = 0
        self.geometry_frames = 0

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.ctx = foxglove.Context()
        options = MCAPWriteOptions(
            profile=fmt.PROFILE,
            chunk_size=512 * 1024,
            compression_threads=0,
            compression=_COMPRESSION[self.compression],
        )
        self.writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self.ctx, writer_options=options)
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
        info_text, geo_text = fmt.run_info_to_json(info)
        run = {"run_info": info_text, "geometry": geo_text, "geometry_every": str(self.geometry_every)}
        run["overrides"] = json.dumps({k: v for k, v in self.overrides.items() if v is not None})
        if self.scenario is not None:
            run["scenario_toml"] = scenario_to_toml(self.scenario)
            run["scenario"] = json.dumps(scenario_to_dict(self.scenario))
        self.writer.write_metadata(fmt.META_RUN, run)
        self.static = SceneUpdateChannel(fmt.TOPIC_STATIC, context=self.ctx)
        # the same channel and schema as a SceneUpdateChannel, fed with bytes from GeometryEncoder
        self.geometry = foxglove.Channel(
            fmt.TOPIC_GEOMETRY, schema=SceneUpdate.get_schema(), message_encoding="protobuf", context=self.ctx
        )
        self._encoder = GeometryEncoder(info.n_spans)
        self._pending: list[tuple[Frame, bool]] = []
        schema = foxglove.Schema(
            name=fmt.SCALARS_SCHEMA_NAME, encoding="jsonschema", data=json.dumps(fmt.SCALARS_SCHEMA).encode()
        )
        self.scalars = foxglove.Channel(fmt.TOPIC_SCALARS, schema=schema, message_encoding="json", context=self.ctx)
        self.static.log(static_scene(info), log_time=0)
        self.writer.flush()
        self._flushed_t = 0.0
        self._last: Frame | None = None
        self._last_has_geometry = False

    def write(self, frame: Frame) -> None:
        if not _finite(frame):
            raise SimulationError(f"non-finite values in the frame at t = {frame.t_s:.4g} s (step {frame.step})")
        self._last_has_geometry = self.frames % self.geometry_every == 0
        self._pending.append((frame, self._last_has_geometry))
        self.geometry_frames += self._last_has_geometry
        self.frames += 1
        self._last = frame
        if frame.t_s - self._flushed_t >= self.flush_every_s:
            self._write_pending()
            self.writer.flush()
            self._flushed_t = frame.t_s
        elif len(self._pending) >= self.batch:
            self._write_pending()

    def _write_pending(self) -> None:
        """Log the frames held back, in the order (and with the bytes) of logging each as it came:
        its geometry (if it has some), then its scalars. The geometry of a batch is encoded at once."""
        pending, self._pending = self._pending, []
        if not pending:
            return
        shapes = iter(self._encoder.encode_many([f for f, geo in pending if geo]))
        texts = scalars_json_many([f for f, _ in pending])
        log_geometry, log_scalars = self.geometry.base.log, self.scalars.base.log  # Channel.log for bytes
        for (f, geo), text in zip(pending, texts, strict=True):
            ns = fmt.t_ns(f.t_s)
            if geo:
                log_geometry(next(shapes), ns, None)
            log_scalars(text, ns, None)

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self.writer is None:
            return
        try:
            self._write_pending()
            if self._last is not None and not self._last_has_geometry:
                # the last frame always carries geometry, so a replay ends on the final shape
                self.geometry.log(self._encoder.encode(self._last), log_time=fmt.t_ns(self._last.t_s))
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
            self.writer.write_metadata(fmt.META_END, end)
        finally:
            self.writer.close()
            self.writer = None
        if self.announce:
            size = self.path.stat().st_size / 1e6
            print(
                f"mcap         {self.path} ({self.frames} frames, {self.geometry_frames} with geometry, {size:.2f} MB)"
            )
