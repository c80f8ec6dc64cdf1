"""The /gallop/scalars messages of format version 2: protobuf `gallop.v2.Scalars`.

The schema is declared here as a protobuf FileDescriptorSet (stored in every recording, so Foxglove
and any protobuf reader decode the messages by name); the writer and the reader both use the message
class the protobuf runtime builds from it, which encodes and decodes the messages.

    message Scalars {                        // SI units; _star: the thesis's scaled values
      int64 step = 1;        double t_s = 2;          double t_star = 3;
      double tension_N = 4;  double tension_star = 5; double energy_J = 6;  double energy_star = 7;
      bool slack = 8;        double y_drift_star = 9;
      repeated double string_swing_deg = 10; repeated double support_pull_N = 11;
      double work_in_J = 12; double damping_loss_J = 13;
      repeated double section_tension_N = 14; repeated double section_tension_star = 15;  // sections
      repeated double tower_vertical_N = 16; repeated double tower_longitudinal_N = 17;   // one a tower
      repeated double tower_transverse_N = 18;
      double ground_clearance_min_m = 19;   // the cable's lowest point above the ground [m]
      repeated double clearance_m = 20;     // several conductors: each pair's distance [m] (`solver.run.clearance`)
      double clearance_min_m = 21;          // the smallest of them [m]
      repeated double spacer_force_N = 22;  // interphase spacers: each one's axial force [N], tension +
      optional double twist_max_deg = 23;   // [torsion]: the largest |twist| of any point [deg]
      optional double twist_mid_deg = 24;   // [torsion]: the twist at mid-span of span 1 [deg], nose-up +
    }

Fields 16-18 (the loads on the towers [N]: vertical down +, longitudinal +x, transverse +y downwind) came
later in version 2: a reader before them ignores them (protobuf skips unknown fields; the file's schema
names them), and files before them have a schema without them (their frames read tower_load_N None).
Field 19 (the ground clearance) likewise: a file whose schema lacks it reads no `ground_clearance_min_m`; fields
20-21 (the distances between conductors, in the order of `clearance.pairs`) likewise, empty for one conductor;
field 22 (the spacers' forces, in `RunInfo.spacers` order) likewise, empty without spacers. Fields 23-24 (the
conductor's twist, `FrameBatch.twist_deg`, issue 21) are proto3 `optional` (explicit presence, so a twist of 0 is
told from none): set only in a run with [torsion]; a file whose schema lacks them, or whose messages do not set
them, reads no twist.

Version 1 files carry the same keys as JSON texts (schema `gallop.Scalars.v1`); `to_dict` gives a
decoded message as the dict a version-1 message gave.
"""

from __future__ import annotations

import functools
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

DOUBLES = ("t_s", "t_star", "tension_N", "tension_star", "energy_J", "energy_star", "y_drift_star")
DOUBLES_LATE = ("work_in_J", "damping_loss_J")
REPEATED = ("string_swing_deg", "support_pull_N")
SECTIONS = ("section_tension_N", "section_tension_star")
#: Frame.tower_load_N's three columns, one repeated field each (a value a tower).
TOWERS = ("tower_vertical_N", "tower_longitudinal_N", "tower_transverse_N")
#: The frame's lowest cable point above the ground [m] (`gallop_viz.analysis.ground`).
GROUND = "ground_clearance_min_m"
#: Each pair of conductors' distance [m] and the smallest of them (a line of several conductors).
CLEARANCE = ("clearance_m", "clearance_min_m")
#: Each interphase spacer's axial force [N].
SPACERS = "spacer_force_N"
#: The conductor's twist [deg] ([torsion] runs): the largest |twist| of any point, the twist at mid-span of span 1.
TWIST = ("twist_max_deg", "twist_mid_deg")

_FIELDS = (
    [("step", "TYPE_INT64", False)]
    + [(name, "TYPE_DOUBLE", False) for name in DOUBLES[:6]]
    + [("slack", "TYPE_BOOL", False), ("y_drift_star", "TYPE_DOUBLE", False)]
    + [(name, "TYPE_DOUBLE", True) for name in REPEATED]
    + [(name, "TYPE_DOUBLE", False) for name in DOUBLES_LATE]
    + [(name, "TYPE_DOUBLE", True) for name in SECTIONS]
    + [(name, "TYPE_DOUBLE", True) for name in TOWERS]
    + [(GROUND, "TYPE_DOUBLE", False)]
    + [(CLEARANCE[0], "TYPE_DOUBLE", True), (CLEARANCE[1], "TYPE_DOUBLE", False)]
    + [(SPACERS, "TYPE_DOUBLE", True)]
    + [(name, "TYPE_DOUBLE", False) for name in TWIST]
)  # field numbers 1, 2, ... in this order
#: The fields with explicit presence (proto3 `optional`: each in a synthetic oneof of its own).
_PRESENCE = set(TWIST)


@functools.cache
def schema_data(full_name: str) -> bytes:
    """The FileDescriptorSet (serialized) declaring message `full_name` ("gallop.v2.Scalars")."""
    package, _, name = full_name.rpartition(".")
    fd = descriptor_pb2.FileDescriptorProto(name=f"{package.replace('.', '/')}/scalars.proto", package=package)
    fd.syntax = "proto3"
    msg = fd.message_type.add(name=name)
    for number, (field_name, kind, repeated) in enumerate(_FIELDS, start=1):
        f = msg.field.add(name=field_name, number=number, type=getattr(descriptor_pb2.FieldDescriptorProto, kind))
        f.label = f.LABEL_REPEATED if repeated else f.LABEL_OPTIONAL
        if field_name in _PRESENCE:
            f.proto3_optional = True
            f.oneof_index = len(msg.oneof_decl)
            msg.oneof_decl.add(name=f"_{field_name}")
    return descriptor_pb2.FileDescriptorSet(file=[fd]).SerializeToString()


_CLASSES: dict[tuple[str, bytes], Any] = {}


def message_class(name: str, data: bytes) -> Any:
    """The protobuf message class `name` of a serialized FileDescriptorSet (a schema's data), built
    by the protobuf runtime in a pool of its own (once per schema)."""
    key = (name, data)
    if key not in _CLASSES:
        pool = descriptor_pool.DescriptorPool()
        for fd in descriptor_pb2.FileDescriptorSet.FromString(data).file:
            pool.Add(fd)
        _CLASSES[key] = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
    return _CLASSES[key]


def scalars_class(name: str) -> Any:
    """The message class of the scalars schema `name` as this gallop writes it."""
    return message_class(name, schema_data(name))


def to_dict(msg: Any) -> dict[str, Any]:
    """A decoded Scalars message as the dict a version-1 JSON message gave (the section and tower fields only
    when the message has them: a file written before the tower fields has a schema without them)."""
    out: dict[str, Any] = {"step": int(msg.step), "slack": bool(msg.slack)}
    for name in DOUBLES + DOUBLES_LATE:
        out[name] = getattr(msg, name)
    for name in REPEATED:
        out[name] = list(getattr(msg, name))
    if len(msg.section_tension_N):
        for name in SECTIONS:
            out[name] = list(getattr(msg, name))
    if TOWERS[0] in msg.DESCRIPTOR.fields_by_name and len(msg.tower_vertical_N):
        for name in TOWERS:
            out[name] = list(getattr(msg, name))
    if GROUND in msg.DESCRIPTOR.fields_by_name:
        out[GROUND] = getattr(msg, GROUND)
    if CLEARANCE[0] in msg.DESCRIPTOR.fields_by_name and len(msg.clearance_m):
        out[CLEARANCE[0]], out[CLEARANCE[1]] = list(msg.clearance_m), msg.clearance_min_m
    if SPACERS in msg.DESCRIPTOR.fields_by_name and len(msg.spacer_force_N):
        out[SPACERS] = list(msg.spacer_force_N)
    if TWIST[0] in msg.DESCRIPTOR.fields_by_name and msg.HasField(TWIST[0]):
        for name in TWIST:
            out[name] = getattr(msg, name)
    return out
