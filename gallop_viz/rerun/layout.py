"""Where the Rerun sink logs each part of a line (`Layout`): entity paths, colours and radii of every row of a
frame's cable, of every conductor's strings, and the closest pair of conductors (issue 20, part 7).

One conductor (as before several existed): world/span_01/cable ..., world/strings, galloping/span_01 ...
Several conductors, each under its own entity (its name escaped as an entity path part):

    world/A/span_01/cable ...    LineStrips3D of conductor A's span 1 (earth wires thinner, in their own colour)
    world/A/span_01/ellipse ...  the trail of that span's worst point
    world/A/strings              conductor A's suspension strings
    world/A/name                 Points3D labelled with the conductor's name, beyond both end towers (static)
    world/clearance              LineStrips3D: the segment joining the closest pair of conductors at each frame,
                                 labelled "A-B 1.92 m" (its true length, the drawing's scale aside)
    clearance/A_B ...            Scalars [m], each pair's smallest distance (`solver.run.clearance.pair_clearance`)
    clearance/min                Scalars [m], the smallest of them
    world/spacers                LineStrips3D, the interphase spacers (`RunInfo.spacers`), one strip each
    spacers/A-B_span_1_at_80_m   Scalars [N], each spacer's axial force (tension +)
    galloping/A/span_01 ...      Scalars [m], the span's largest peak-to-peak amplitude so far
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pyarrow as pa
import rerun as rr

from gallop_viz.sinks import drawing
from solver import LineGeometry
from solver.run.clearance import pair_clearance, pair_names, pairs

# Negative radii are UI points in Rerun: a line 600 m away stays visible at any zoom.
CABLE_RADIUS = -2.0
STRING_RADIUS = -2.5
CLEARANCE_RADIUS = -4.0


def packed(rgb: tuple[int, int, int]) -> int:
    """An opaque colour as Rerun's packed 0xRRGGBBAA."""
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


@dataclasses.dataclass(frozen=True)
class Layout:
    """The entity paths and styles of a line's rows (R = conductors x spans) and conductors."""

    geometry: LineGeometry
    rows: tuple[str, ...]  # each row's entity (its cable at <row>/cable, its trail at <row>/ellipse)
    galloping: tuple[str, ...]  # each row's amplitude series
    strings: tuple[str, ...]  # each conductor's strings' entity
    scaled: tuple[str, ...]  # the entities the drawing's scale transform goes on (besides ground, towers, arms)
    row_rgb: np.ndarray  # (R, 3) each row's colour
    row_radius: np.ndarray  # (R,) each row's radius [UI points, negative]

    @staticmethod
    def of(g: LineGeometry) -> Layout:
        names = [rr.escape_entity_path_part(c.name) for c in g.conductors]
        spans = [span for _, span in drawing.row_names(g)]
        parts = [f"{names[c]}/{s}" if names else s for c, s in zip(g.row_conductor.tolist(), spans, strict=True)]
        rows = tuple(f"world/{p}" for p in parts)
        galloping = tuple(f"galloping/{p}" for p in parts)
        strings = tuple(f"world/{n}/strings" for n in names) or ("world/strings",)
        if names:
            scaled = tuple(f"world/{n}" for n in names) + ("world/clearance", "world/spacers")
        else:
            scaled = rows + (("world/strings",) if g.n_spans > 1 else ())
        rgb = np.array([drawing.conductor_rgb(g, c) for c in g.row_conductor], dtype=np.int64)
        radius = np.array([CABLE_RADIUS * drawing.conductor_width(g, c) for c in g.row_conductor])
        return Layout(g, rows, galloping, strings, scaled, rgb, radius)

    @property
    def several(self) -> bool:
        return bool(self.geometry.conductors)

    def cable(self, row: int) -> str:
        return f"{self.rows[row]}/cable"

    def trail(self, row: int) -> str:
        return f"{self.rows[row]}/ellipse"

    def row_colors(self, slack: np.ndarray, row: int) -> np.ndarray:
        """Packed colours (B,) of row `row` in frames whose `slack` flags (B,) are given: red while slack."""
        return np.where(slack, packed(drawing.SLACK_RGB), packed(tuple(self.row_rgb[row]))).astype(np.uint32)

    def log_static(self, rec: rr.RecordingStream) -> None:
        """Each row's radius, each conductor's strings' style and name label, the clearance series (static)."""
        g = self.geometry
        for k, path in enumerate(self.rows):
            rec.log(f"{path}/cable", rr.LineStrips3D.from_fields(radii=[self.row_radius[k]]), static=True)
        strings = rr.LineStrips3D.from_fields(radii=[STRING_RADIUS], colors=[*drawing.STRING_RGB, 255])
        if g.n_spans > 1:
            for path in self.strings:
                rec.log(path, strings, static=True)
        if not self.several:
            return
        for c, (place, path) in enumerate(zip(g.conductors, self.strings, strict=True)):
            at = [[x, place.attach_y_m, place.attach_z_m] for x in (-15.0, g.length_m + 15.0)]  # beyond the end towers
            label = rr.Points3D(at, labels=[place.name] * 2, colors=[[*drawing.conductor_rgb(g, c), 255]],
                                radii=-3.0, show_labels=True)  # fmt: skip
            rec.log(path.rsplit("/", 1)[0] + "/name", label, static=True)
        color = [*drawing.CLEARANCE_RGB, 255]
        rec.log("world/clearance", rr.LineStrips3D.from_fields(radii=[CLEARANCE_RADIUS], colors=color), static=True)
        rec.log("clearance/min", rr.SeriesLines(names="closest pair [m]", colors=color, widths=2.0), static=True)
        for label, path in zip(self.pair_labels(), self.pair_paths(), strict=True):
            rec.log(path, rr.SeriesLines(names=f"{label} [m]", widths=1.0), static=True)

    def log_clearance(self, rec: rr.RecordingStream, b, idx: list) -> None:
        """The closest pair of conductors joined by a segment labelled with its distance, and every pair's
        distance as a series, for the frames of `b` (`solver.run.clearance.pair_clearance`)."""
        g, dist = self.geometry, b.clearance_m
        if dist is None:  # frames without their distances (recordings made before the solver gave them)
            dist = pair_clearance(b.cable_xyz, g)[0]
        best, closest, _, seg = drawing.closest_pair(b.cable_xyz, g, dist)  # the closest pair's points alone
        names = self.pair_labels()
        labels = [f"{names[p]} {d:.2f} m" for p, d in zip(best.tolist(), closest.tolist(), strict=True)]
        cols = rr.LineStrips3D.columns(strips=strips(seg), labels=labels)
        rec.send_columns("world/clearance", indexes=idx, columns=cols)
        rec.send_columns("clearance/min", indexes=idx, columns=rr.Scalars.columns(scalars=closest))
        for path, series in zip(self.pair_paths(), dist.T, strict=True):
            rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=series))

    def log_spacers(self, rec: rr.RecordingStream, info, b, idx: list) -> None:
        """The spacers between the conductors at the frames of `b`, and their forces (when the frames have them)."""
        n_spacers = len(info.spacers)
        segs = drawing.spacer_segments(info, b.cable_xyz).reshape(-1, 2, 3)
        cols = rr.LineStrips3D.columns(strips=strips(segs)).partition(np.full(len(b), n_spacers))
        rec.send_columns("world/spacers", indexes=idx, columns=cols)
        if b.spacer_force_N is not None:
            for path, series in zip(self.spacer_paths(info), np.asarray(b.spacer_force_N).T, strict=True):
                rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=series))

    @staticmethod
    def spacer_paths(info) -> list[str]:
        return [f"spacers/{rr.escape_entity_path_part(sp.label.replace(' ', '_'))}" for sp in info.spacers]

    def section_rgba(self, conductor: str) -> list[int] | None:
        """The colour of a tension section's series: its conductor's (None on a line of one: Rerun's own)."""
        names = [c.name for c in self.geometry.conductors]
        return [*drawing.conductor_rgb(self.geometry, names.index(conductor)), 255] if conductor in names else None

    def pair_paths(self) -> list[str]:
        """Each pair's clearance series."""
        return [f"clearance/{rr.escape_entity_path_part(name)}" for name in pair_names(self.geometry)]

    def pair_labels(self) -> list[str]:
        g = self.geometry
        return [f"{g.conductors[i].name}-{g.conductors[j].name}" for i, j in pairs(g)]


def strips(xyz):
    """Line strips [m] - an (S, P, 3) array, or a list of (P_s, 3) arrays - in the Arrow type
    `LineStrips3D` takes as it is (every strip the sink logs goes through this). Rerun's own conversion loops
    over the strips in Python and wraps numpy's memory, which its threads then free under the GIL: here the
    float32 points are written once into memory of Arrow's own."""
    if not len(xyz) or not np.size(xyz[0]):
        return xyz  # no strips, or empty ones: Rerun's own conversion
    if isinstance(xyz, np.ndarray):
        offsets = _offsets(*xyz.shape[:2])
    else:
        lengths = [len(a) for a in xyz]
        offsets = _owned(np.cumsum([0, *lengths]), np.int32)
        xyz = np.concatenate(xyz)
    points = pa.FixedSizeListArray.from_arrays(_owned(xyz, np.float32), type=_POINT)
    return pa.ListArray.from_arrays(offsets, points, type=_STRIP)


def _owned(values: np.ndarray, dtype) -> pa.Array:
    """The values, flat, converted to `dtype` in one pass into memory of Arrow's own (a strided view
    read in place: `reshape(-1)` would copy it first)."""
    dtype = np.dtype(dtype)
    buf = pa.allocate_buffer(values.size * dtype.itemsize)
    np.frombuffer(buf, dtype=dtype).reshape(values.shape)[...] = values
    return pa.Array.from_buffers(pa.from_numpy_dtype(dtype), values.size, [None, buf])


@functools.lru_cache(maxsize=64)
def _offsets(n: int, step: int) -> pa.Array:
    """int32 offsets 0, step, ..., n step of n strips of `step` points (immutable, so shared)."""
    return _owned(np.arange(n + 1) * step, np.int32)


#: The Arrow types of line strips and of their points, as Rerun's own conversion gives them.
_STRIP = rr.components.LineStrip3DBatch(np.zeros((1, 2, 3))).as_arrow_array().type
_POINT = _STRIP.value_type
