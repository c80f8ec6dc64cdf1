"""The /gallop/static and /gallop/geometry messages: foxglove.SceneUpdate (protobuf). Drawing
conventions: x along the line, z up, metres, in the frame `line`.

`static_scene` and `geometry_scene` build them with the Foxglove SDK's message classes (which encode
them). `GeometryMessage` is what the recording writes every geometry frame: the same SceneUpdate as a
message of the class the protobuf runtime builds from the SDK's own schema, kept from frame to frame
so that only the points' coordinates and the time stamps are set (~0.35 us a point, against ~0.6 us
for building the SDK's Point3 objects: bench/mcap_bench.py); the protobuf runtime encodes it.
"""

from __future__ import annotations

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

from gallop_viz.recording import format as fmt
from gallop_viz.recording.scalars import message_class
from solver import RunInfo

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


def geometry_scene(t_s: float, cable_xyz: np.ndarray, pivot_xyz: np.ndarray, end_xyz: np.ndarray) -> SceneUpdate:
    """One LineStrip entity per span (`cable/span_K`, K from 1: the rows of cable_xyz (N, P, 3), conductor by
    conductor on a line of several: `LineGeometry.row_label` names them) and, on a line
    with inner supports, the strings as a LineList of (pivot, lower end) pairs (K, 3) [m]."""
    stamp = _stamp(t_s)
    entities = [
        SceneEntity(
            timestamp=stamp,
            frame_id=FRAME_ID,
            id=f"cable/span_{k + 1}",
            lines=[_line(LinePrimitiveLineType.LineStrip, span, CABLE_RGBA, 2.0)],
        )
        for k, span in enumerate(cable_xyz)
    ]
    if len(pivot_xyz):
        pairs = np.stack([pivot_xyz, end_xyz], axis=1)
        line = _line(LinePrimitiveLineType.LineList, pairs, STRING_RGBA, 3.0)
        entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME_ID, id="strings", lines=[line]))
    return SceneUpdate(entities=entities)


def scene_schema() -> tuple[str, str, bytes]:
    """foxglove.SceneUpdate's schema as the SDK declares it: (name, encoding, FileDescriptorSet)."""
    schema = SceneUpdate.get_schema()
    return schema.name, schema.encoding, schema.data


class GeometryMessage:
    """`geometry_scene` of a run's frames as one protobuf message whose points are set in place:
    cable (N, P, 3) and, when the line has inner supports, K strings (K pivots, K lower ends)."""

    def __init__(self, n_spans: int, n_points: int, n_strings: int) -> None:
        name, _, data = scene_schema()
        self.msg = message_class(name, data)()
        parts = [
            (f"cable/span_{k + 1}", LinePrimitiveLineType.LineStrip, CABLE_RGBA, 2.0, n_points) for k in range(n_spans)
        ]
        if n_strings:
            parts.append(("strings", LinePrimitiveLineType.LineList, STRING_RGBA, 3.0, 2 * n_strings))
        for entity_id, kind, rgba, thickness, n in parts:
            line = self.msg.entities.add(frame_id=FRAME_ID, id=entity_id).lines.add(
                type=int(kind), thickness=thickness, scale_invariant=True
            )
            line.color.r, line.color.g, line.color.b, line.color.a = rgba
            for _ in range(n):
                line.points.add()
        self._points = [p for e in self.msg.entities for p in e.lines[0].points]  # the spans', the strings'
        self._y_set = False  # some point has y != 0 (the in-plane lines of a 2-D run leave y unset)

    def encode(self, t_s: float, cable: np.ndarray, pivots: np.ndarray, ends: np.ndarray) -> bytes:
        ns = fmt.t_ns(t_s)
        for entity in self.msg.entities:
            entity.timestamp.seconds, entity.timestamp.nanos = divmod(ns, 1_000_000_000)
        strings = np.stack([pivots, ends], axis=1).reshape(-1, 3)  # each string's pivot, then its lower end
        xyz = np.concatenate([cable.reshape(-1, 3), strings])
        y_now = bool(xyz[:, 1].any())
        if y_now or self._y_set:
            for p, x, y, z in zip(self._points, *xyz.T.tolist(), strict=True):
                p.x = x
                p.y = y
                p.z = z
        else:  # y = 0 everywhere, and already 0 in the message
            for p, x, z in zip(self._points, *xyz[:, ::2].T.tolist(), strict=True):
                p.x = x
                p.z = z
        self._y_set = y_now
        return self.msg.SerializeToString()
