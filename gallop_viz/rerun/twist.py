"""The conductor's twist in Rerun (issue 21, a run with [torsion]; `FrameBatch.twist_deg`):

    twist/max_deg                Scalars [deg], the largest |twist| of any point of any conductor
    twist/mid_deg                Scalars [deg], the twist at mid-span of span 1 (of the first conductor), nose-up +
    world/span_01/twist          LineStrips3D: a segment TWIST_MARKER_M long across the conductor at mid-span of
                                 span 1, turned by twist_mid_deg in the y-z plane (`analysis.twist.twist_marker`;
                                 the windward end rises for a nose-up twist), labelled with the twist; under the
                                 span's entity, so the drawing's scale enlarges it (its angle stays true: the scale
                                 is the same in height and across the line). world/A/span_01/twist on a line of
                                 several conductors.

Logged from the first frame that carries the twist (a RunInfo does not say whether the run has [torsion]): the
styles once (static), then per batch one `send_columns` per entity.
"""

from __future__ import annotations

import rerun as rr

from gallop_viz.analysis.twist import mid_span_point, twist_marker
from gallop_viz.rerun.layout import strips
from solver.run.batch import FrameBatch

TWIST_PATHS = ("twist/max_deg", "twist/mid_deg")
TWIST_RGB = (230, 120, 0)
MARKER_RADIUS = -3.0


class TwistLog:
    """Logs the twist of the batches that carry it; `on` once it has."""

    def __init__(self, marker_path: str) -> None:
        self.marker_path = marker_path  # `<row 0's entity>/twist`
        self.on = False

    def log_static(self, rec: rr.RecordingStream) -> None:
        self.on = True
        color = [*TWIST_RGB, 255]
        rec.log(TWIST_PATHS[0], rr.SeriesLines(names="largest |twist| [deg]", colors=color, widths=2.0), static=True)
        rec.log(TWIST_PATHS[1], rr.SeriesLines(names="mid-span of span 1 [deg]", widths=1.5), static=True)
        look = rr.LineStrips3D.from_fields(radii=[MARKER_RADIUS], colors=[color])
        rec.log(self.marker_path, look, static=True)

    def log(self, rec: rr.RecordingStream, b: FrameBatch, idx: list) -> None:
        """The twist series and the marker of the frames of `b` (nothing for frames without twist)."""
        if b.twist_deg is None:
            return
        if not self.on:
            self.log_static(rec)
        top, mid = b.twist_max_deg, b.twist_mid_deg
        rec.send_columns(TWIST_PATHS[0], indexes=idx, columns=rr.Scalars.columns(scalars=top))
        rec.send_columns(TWIST_PATHS[1], indexes=idx, columns=rr.Scalars.columns(scalars=mid))
        segs = twist_marker(mid_span_point(b.cable_xyz), mid)
        labels = [f"twist {x:+.2f} deg" for x in mid.tolist()]
        rec.send_columns(
            self.marker_path, indexes=idx, columns=rr.LineStrips3D.columns(strips=strips(segs), labels=labels)
        )
