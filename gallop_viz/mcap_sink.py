"""McapSink: write a run to an MCAP file that Foxglove displays and `gallop replay/info/compare` read.

Format: see `mcap_format` (topics, schemas, metadata) and recordings/README.md.
Crash safety: the header, metadata and static scene are flushed before the first frame; the open
chunk is flushed every `flush_every_s` of simulated time (0.5 s by default), so a SIGKILL loses at
most that much; Ctrl-C/SIGTERM and solver failures reach `end`, which writes `gallop.end` and
closes the file with its index. A frame with non-finite values stops the run (SimulationError)
and is not written.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

import foxglove
import numpy as np
from foxglove.channels import SceneUpdateChannel
from foxglove.mcap import MCAPWriteOptions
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
    """One LineStrip entity per span (`cable/span_K`, K from 1) and the strings as a LineList."""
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
    scal = (f.t_s, f.tension_N, f.tension_star, f.energy_J)
    arrays = (f.cable_xyz, f.string_end_xyz, f.support_pull_N)
    return all(math.isfinite(x) for x in scal) and all(bool(np.isfinite(a).all()) for a in arrays)


class McapSink(Sink):
    """Writes one run to `path` (overwritten). `scenario`/`overrides` are stored so the run can be
    re-run; geometry goes out every `geometry_every`-th frame (and at the last one), scalars at
    every frame."""

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario | None = None,
        overrides: dict | None = None,
        command: list[str] | None = None,
        geometry_every: int = 1,
        flush_every_s: float = 0.5,
        announce: bool = False,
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
        self.writer = None
        self.frames = 0
        self.geometry_frames = 0

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.ctx = foxglove.Context()
        options = MCAPWriteOptions(profile=fmt.PROFILE, chunk_size=512 * 1024, compression_threads=0)
        self.writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self.ctx, writer_options=options)
        self.writer.write_metadata(
            fmt.META_RECORDING,
            {
                "format": fmt.FORMAT,
                "format_version": str(fmt.FORMAT_VERSION),
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                "versions": json.dumps(fmt.versions()),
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
        self.geometry = SceneUpdateChannel(fmt.TOPIC_GEOMETRY, context=self.ctx)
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
        ns = fmt.t_ns(frame.t_s)
        self._last_has_geometry = self.frames % self.geometry_every == 0
        if self._last_has_geometry:
            self.geometry.log(geometry_scene(frame), log_time=ns)
            self.geometry_frames += 1
        self.scalars.log(json.dumps(scalars_message(frame)).encode(), log_time=ns)
        self.frames += 1
        self._last = frame
        if frame.t_s - self._flushed_t >= self.flush_every_s:
            self.writer.flush()
            self._flushed_t = frame.t_s

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        if self.writer is None:
            return
        try:
            if self._last is not None and not self._last_has_geometry:
                # the last frame always carries geometry, so a replay ends on the final shape
                self.geometry.log(geometry_scene(self._last), log_time=fmt.t_ns(self._last.t_s))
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
