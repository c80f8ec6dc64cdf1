"""The /gallop/static and /gallop/geometry messages: foxglove.SceneUpdate (protobuf).

`static_scene` and `geometry_scene` build them with the Foxglove SDK's message classes (the reference);
`GeometryEncoder` writes the bytes of `geometry_scene` for many frames by a compiled pass, and `scene`
(compiled) one frame's, for the recording's record writer (`mcap_records`).
"""

from __future__ import annotations

import functools

import numpy as np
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

from gallop_viz.recording import format as fmt
from solver import Frame, RunInfo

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
        """The bytes of each frame's `geometry_scene`, by one compiled pass (`_encode_scenes`)."""
        if not frames:
            return []
        cable, pivots, ends = (
            np.ascontiguousarray(np.stack([getattr(f, name) for f in frames]), dtype=float)
            for name in ("cable_xyz", "string_pivot_xyz", "string_end_xyz")
        )
        b, n_spans, n_pts = cable.shape[:3]
        consts, bounds = self.layout(n_spans, pivots.shape[1])
        ns = fmt.t_ns_array([f.t_s for f in frames])
        out = np.empty(b * frame_bound(consts, n_spans, n_pts, pivots.shape[1]), dtype=np.uint8)
        ends_at = np.empty(b, dtype=np.int64)
        _encode_scenes(*float_bits(cable, pivots, ends), ns, consts, bounds, out, ends_at)
        data = out[: ends_at[-1]].tobytes()
        at = [0, *ends_at.tolist()]
        return [data[i:j] for i, j in zip(at[:-1], at[1:], strict=True)]

    @functools.lru_cache(maxsize=8)  # noqa: B019 - a handful of shapes per encoder
    def layout(self, n_spans: int, n_str: int) -> tuple[np.ndarray, np.ndarray]:
        """(the parts' constant bytes, their bounds) for `scene`: the N spans, then the strings."""
        parts = self._parts[:n_spans] + (self._parts[-1:] if n_str else [])
        consts = np.frombuffer(b"".join(piece for part in parts for piece in part), np.uint8)
        bounds = np.cumsum([0] + [len(piece) for part in parts for piece in part]).astype(np.int64)
        return consts, bounds


def frame_bound(consts: np.ndarray, n_spans: int, n_pts: int, n_str: int) -> int:
    """A bound on the bytes of one frame's SceneUpdate."""
    return len(consts) + (n_spans + 1) * 64 + (n_spans * n_pts + 2 * n_str) * 29


def float_bits(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """The float64 arrays (C-contiguous) as their uint64 bits, for `scene`."""
    return tuple(a.view(np.uint64) for a in arrays)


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


_SIGN = np.uint64(0x7FFFFFFFFFFFFFFF)


@njit(cache=True)
def _point_len(bits):  # pragma: no cover - compiled
    n = 2
    for c in range(3):
        if bits[c] & _SIGN:
            n += 9
    return n


@njit(cache=True)
def _point(d, bits):  # pragma: no cover - compiled
    """A `points` field (key 0x2a, one length byte) holding x, y, z (keys 0x09, 0x11, 0x19 + 8
    little-endian bytes), a coordinate of 0.0 or -0.0 left out, as proto3 and the SDK do; its size.
    The bytes are taken from the bits by shifts, which LLVM merges into one 8-byte store (2.6x
    faster than copying them from a byte view)."""
    n = 2
    for c in range(3):
        b = bits[c]
        if b & _SIGN:
            d[n] = 0x09 + 8 * c
            for i in range(8):
                d[n + 1 + i] = np.uint8((b >> np.uint64(8 * i)) & np.uint64(0xFF))
            n += 9
    d[0] = 0x2A
    d[1] = n - 2
    return n


@njit(cache=True)
def scene(d, ns, cb, pb, eb, consts, bounds):  # pragma: no cover - compiled
    """One frame's SceneUpdate at d[0:]; its size. cb: the cable's (N, P, 3) float64 bits, pb and eb
    the strings' pivots and ends (K, 3) likewise; ns: the time stamp [ns];
    consts[bounds[3k]:bounds[3k + 3]]: part k's entity head (frame id and id fields), the
    LinePrimitive's fields before its points and after them (parts: the N spans, then the strings)."""
    sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
    stamp_len = 0
    if sec != 0:
        stamp_len += 1 + _varint_len(sec)
    if nsec != 0:
        stamp_len += 1 + _varint_len(nsec)
    n_spans, n_pts, n_str = cb.shape[0], cb.shape[1], pb.shape[0]
    o = 0
    for k in range(n_spans + (1 if n_str else 0)):
        n_bytes = 0
        if k < n_spans:
            for q in range(n_pts):
                n_bytes += _point_len(cb[k, q])
        else:
            for q in range(n_str):
                n_bytes += _point_len(pb[q]) + _point_len(eb[q])
        h0, h1, p1, s1 = bounds[3 * k], bounds[3 * k + 1], bounds[3 * k + 2], bounds[3 * k + 3]
        line_len = (p1 - h1) + n_bytes + (s1 - p1)
        stamp_field = 1 + _varint_len(stamp_len) + stamp_len
        entity_len = stamp_field + (h1 - h0) + 1 + _varint_len(line_len) + line_len
        d[o] = 0x12
        o = _put_varint(d, o + 1, entity_len)
        d[o] = 0x0A
        o = _put_varint(d, o + 1, stamp_len)
        if sec != 0:
            d[o] = 0x08
            o = _put_varint(d, o + 1, sec)
        if nsec != 0:
            d[o] = 0x10
            o = _put_varint(d, o + 1, nsec)
        for i in range(h0, h1):
            d[o] = consts[i]
            o += 1
        d[o] = 0x5A
        o = _put_varint(d, o + 1, line_len)
        for i in range(h1, p1):
            d[o] = consts[i]
            o += 1
        if k < n_spans:
            for q in range(n_pts):
                o += _point(d[o:], cb[k, q])
        else:
            for q in range(n_str):
                o += _point(d[o:], pb[q])
                o += _point(d[o:], eb[q])
        for i in range(p1, s1):
            d[o] = consts[i]
            o += 1
    return o


@njit(cache=True)
def _encode_scenes(cb, pb, eb, ns, consts, bounds, out, ends):  # pragma: no cover - compiled
    """The SceneUpdate bytes of B frames back to back in `out`, frame j ending at ends[j]."""
    o = 0
    for f in range(cb.shape[0]):
        o += scene(out[o:], ns[f], cb[f], pb[f], eb[f], consts, bounds)
        ends[f] = o
