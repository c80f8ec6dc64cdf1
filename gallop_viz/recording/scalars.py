"""The /gallop/scalars messages of format version 2: protobuf `gallop.v2.Scalars`.

Version 1 wrote JSON texts; formatting a float as text costs ~0.8 us here, a dozen per frame, which
alone made the MCAP sink cost more than a fast solver's frame. Protobuf carries the doubles as their
bits: the sink's compiled record pass (`mcap_records`) writes each frame's message by `message`
(`encode_batch`: a batch's messages as bytes), the reader decodes with the protobuf runtime from the
file's own FileDescriptorSet, and Foxglove plots the fields by name.

    message Scalars {                        // SI units; _star: the thesis's scaled values
      int64 step = 1;        double t_s = 2;          double t_star = 3;
      double tension_N = 4;  double tension_star = 5; double energy_J = 6;  double energy_star = 7;
      bool slack = 8;        double y_drift_star = 9;
      repeated double string_swing_deg = 10; repeated double support_pull_N = 11;
      double work_in_J = 12; double damping_loss_J = 13;
      repeated double section_tension_N = 14; repeated double section_tension_star = 15;  // sections
    }

The writer puts every singular field in (zeros included: any protobuf reader takes them) and the
repeated ones packed; the section fields only on a line of several tension sections.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from google.protobuf import descriptor_pb2
from numba import njit

from gallop_viz.recording.scene import _put_varint

#: Singular double fields in field-number order from 2 (t_s = 2 ... y_drift_star = 9 skipping
#: slack = 8, then work_in_J = 12, damping_loss_J = 13).
DOUBLES = ("t_s", "t_star", "tension_N", "tension_star", "energy_J", "energy_star", "y_drift_star")
DOUBLES_LATE = ("work_in_J", "damping_loss_J")
REPEATED = ("string_swing_deg", "support_pull_N")
SECTIONS = ("section_tension_N", "section_tension_star")

_FIELDS = (
    [("step", 1, "TYPE_INT64", False)]
    + [(name, n, "TYPE_DOUBLE", False) for name, n in zip(DOUBLES[:6], range(2, 8), strict=True)]
    + [("slack", 8, "TYPE_BOOL", False), ("y_drift_star", 9, "TYPE_DOUBLE", False)]
    + [(REPEATED[0], 10, "TYPE_DOUBLE", True), (REPEATED[1], 11, "TYPE_DOUBLE", True)]
    + [(DOUBLES_LATE[0], 12, "TYPE_DOUBLE", False), (DOUBLES_LATE[1], 13, "TYPE_DOUBLE", False)]
    + [(SECTIONS[0], 14, "TYPE_DOUBLE", True), (SECTIONS[1], 15, "TYPE_DOUBLE", True)]
)


@functools.cache
def schema_data(full_name: str) -> bytes:
    """The FileDescriptorSet (serialized) declaring message `full_name` ("gallop.v2.Scalars")."""
    package, _, name = full_name.rpartition(".")
    fd = descriptor_pb2.FileDescriptorProto(name=f"{package.replace('.', '/')}/scalars.proto", package=package)
    fd.syntax = "proto3"
    msg = fd.message_type.add(name=name)
    for field_name, number, kind, repeated in _FIELDS:
        f = msg.field.add(name=field_name, number=number, type=getattr(descriptor_pb2.FieldDescriptorProto, kind))
        f.label = f.LABEL_REPEATED if repeated else f.LABEL_OPTIONAL
    return descriptor_pb2.FileDescriptorSet(file=[fd]).SerializeToString()


def encode_batch(
    steps: np.ndarray,
    values: np.ndarray,
    slack: np.ndarray,
    swing: np.ndarray,
    pull: np.ndarray,
    sections: np.ndarray | None = None,
) -> list[bytes]:
    """The messages of B frames: steps (B,), values (B, 9) = DOUBLES + DOUBLES_LATE, slack (B,),
    swing and pull (B, K), sections (B, 2, S) = (section_tension_N, section_tension_star) or None."""
    b = len(steps)
    if not b:
        return []
    k = swing.shape[1]
    sec = np.zeros((b, 2, 0)) if sections is None else np.ascontiguousarray(sections, dtype=float)
    out = np.empty(b * bound(k, sec.shape[2]), dtype=np.uint8)
    ends = np.empty(b, dtype=np.int64)
    _encode(
        np.ascontiguousarray(steps, dtype=np.int64),
        np.ascontiguousarray(values, dtype=float).view(np.uint64),
        np.ascontiguousarray(slack, dtype=np.uint8),
        np.ascontiguousarray(swing, dtype=float).reshape(b, k).view(np.uint64),
        np.ascontiguousarray(pull, dtype=float).reshape(b, k).view(np.uint64),
        sec.view(np.uint64),
        out,
        ends,
    )
    data = out[: ends[-1]].tobytes()
    at = [0, *ends.tolist()]
    return [data[i:j] for i, j in zip(at[:-1], at[1:], strict=True)]


@njit(cache=True)
def _put_double(d, o, key, u):  # pragma: no cover - compiled
    d[o] = key
    for i in range(8):
        d[o + 1 + i] = np.uint8((u >> np.uint64(8 * i)) & np.uint64(0xFF))
    return o + 9


@njit(cache=True)
def _put_packed(d, o, key, row):  # pragma: no cover - compiled
    d[o] = key
    o = _put_varint(d, o + 1, 8 * row.shape[0])
    for j in range(row.shape[0]):
        u = row[j]
        for i in range(8):
            d[o + i] = np.uint8((u >> np.uint64(8 * i)) & np.uint64(0xFF))
        o += 8
    return o


@njit(cache=True)
def message(d, step, v, slack, swing, pull, sec):  # pragma: no cover - compiled
    """One Scalars message at d[0:]; its size. v: the bits of DOUBLES + DOUBLES_LATE (9,), swing and
    pull (K,) and sec (2, S) the bits of their doubles."""
    d[0] = 0x08  # field 1, varint
    n = _put_varint(d, 1, step)
    for i in range(6):  # fields 2-7, fixed64
        n = _put_double(d, n, 0x11 + 8 * i, v[i])
    d[n] = 0x40  # field 8, varint
    d[n + 1] = 1 if slack else 0
    n = _put_double(d, n + 2, 0x49, v[6])  # field 9
    if swing.shape[0]:
        n = _put_packed(d, n, 0x52, swing)  # field 10
        n = _put_packed(d, n, 0x5A, pull)  # field 11
    n = _put_double(d, n, 0x61, v[7])  # field 12
    n = _put_double(d, n, 0x69, v[8])  # field 13
    if sec.shape[1]:
        n = _put_packed(d, n, 0x72, sec[0])  # field 14
        n = _put_packed(d, n, 0x7A, sec[1])  # field 15
    return n


@njit(cache=True)
def _encode(steps, values, slack, swing, pull, sec, out, ends):  # pragma: no cover - compiled
    """Messages back to back in `out`, message j ending at ends[j] (each written through a view of
    `out` from its start: indices known >= 0 compile to plain stores)."""
    o = 0
    for f in range(steps.shape[0]):
        o += message(out[o:], steps[f], values[f], slack[f], swing[f], pull[f], sec[f])
        ends[f] = o


def bound(n_strings: int, n_sections: int) -> int:
    """A bound on the bytes of one message."""
    return 11 + 10 * 9 + 2 + 2 * (11 + 8 * n_strings) + (2 * (11 + 8 * n_sections) if n_sections else 0)


def to_dict(msg: Any) -> dict[str, Any]:
    """A decoded Scalars message as the dict a version-1 JSON message gave (the section fields only
    when the message has them)."""
    out: dict[str, Any] = {"step": int(msg.step), "slack": bool(msg.slack)}
    for name in DOUBLES + DOUBLES_LATE:
        out[name] = getattr(msg, name)
    for name in REPEATED:
        out[name] = list(getattr(msg, name))
    if len(msg.section_tension_N):
        for name in SECTIONS:
            out[name] = list(getattr(msg, name))
    return out
