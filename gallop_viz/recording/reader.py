"""Read a gallop MCAP recording back: its RunInfo, its scalars, and a stream of solver Frames.

    rec = open_recording("run.mcap")       # one pass: metadata, scalars, counts; says if truncated
    rec.info, rec.status, rec.t_s, rec.tension_N
    for frame in rec.frames(): ...           # a second, streaming pass; Frames as the solver made them

The file is read sequentially (the `mcap` package's StreamReader, on which its NonSeekingReader is
built; it checks each chunk's CRC), so a file cut off by a kill or a crash yields every record up to
its last complete chunk; `rec.truncated` then says so and `describe_end()` gives the one-line note. Every problem is an
InputError naming the file: missing, empty, not MCAP, an MCAP file that is not a gallop recording,
or a recording from a newer format version.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from gallop_viz.recording import format as fmt
from gallop_viz.recording import scalars as mcap_scalars
from solver import Frame, RunInfo, RunStats
from solver.errors import InputError

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class ChannelCount:
    topic: str
    schema: str
    encoding: str
    messages: int = 0


@dataclass
class Recording:
    """What a recording holds. Scalar series are numpy arrays, one entry per frame."""

    path: Path
    recording_meta: dict[str, str]
    run_meta: dict[str, str]
    end_meta: dict[str, str] | None
    info: RunInfo
    truncated: bool
    problem: str
    channels: dict[str, ChannelCount]
    scalars: list[dict[str, Any]] = field(repr=False)
    geometry_times_ns: list[int] = field(repr=False)
    #: the MCAP footer was read (a truncated file with a footer was closed by its writer, then cut or damaged)
    footer: bool = False

    @property
    def format_version(self) -> int:
        return int(self.recording_meta.get("format_version", "0"))

    @property
    def status(self) -> str:
        """complete | interrupted | failed (the writer said so) | truncated (the writer never closed the file,
        or it was cut or damaged after: its end was not read)."""
        if self.end_meta is not None and not self.truncated:
            return self.end_meta.get("status", "complete")
        return "truncated"

    @property
    def complete(self) -> bool:
        return self.status == "complete" and not self.truncated

    @property
    def scenario_toml(self) -> str | None:
        return self.run_meta.get("scenario_toml")

    def series(self, key: str) -> np.ndarray:
        return np.array([m[key] for m in self.scalars], dtype=float)

    @property
    def ground_clearance_min_m(self) -> np.ndarray | None:
        """(frames,) each frame's lowest cable point above the ground [m]; None for a recording made before it."""
        if not self.scalars or mcap_scalars.GROUND not in self.scalars[0]:
            return None
        return np.array([m[mcap_scalars.GROUND] for m in self.scalars], dtype=float)

    @property
    def clearance_m(self) -> np.ndarray | None:
        """(frames, pairs) each pair of conductors' distance [m], pairs in `solver.run.clearance.pairs` order of the
        recording's geometry; None for a recording of one conductor (or made before clearances existed)."""
        key = mcap_scalars.CLEARANCE[0]
        if not self.scalars or key not in self.scalars[0]:
            return None
        return np.array([m[key] for m in self.scalars], dtype=float)

    @property
    def twist_deg(self) -> np.ndarray | None:
        """(frames, 2) the conductor's twist [deg] (`FrameBatch.twist_deg`: the largest |twist| of any point, the
        twist at mid-span of span 1); None for a recording of a run without [torsion] (or made before the twist)."""
        if not self.scalars or mcap_scalars.TWIST[0] not in self.scalars[0]:
            return None
        return np.array([[m[k] for k in mcap_scalars.TWIST] for m in self.scalars], dtype=float)

    @property
    def twist_max_deg(self) -> np.ndarray | None:
        """(frames,) the largest |twist| of any point [deg]; None without twist."""
        twist = self.twist_deg
        return None if twist is None else twist[:, 0]

    @property
    def twist_mid_deg(self) -> np.ndarray | None:
        """(frames,) the twist at mid-span of span 1 [deg], nose-up +; None without twist."""
        twist = self.twist_deg
        return None if twist is None else twist[:, 1]

    @property
    def tower_load_N(self) -> np.ndarray | None:
        """(frames, towers, 3) the loads on the towers [N] (`Frame.tower_load_N`); None for a recording made before
        tower loads existed."""
        if not self.scalars or mcap_scalars.TOWERS[0] not in self.scalars[0]:
            return None
        return np.stack([np.array([m[k] for k in mcap_scalars.TOWERS], dtype=float).T for m in self.scalars])

    @property
    def t_s(self) -> np.ndarray:
        return self.series("t_s")

    @property
    def tension_N(self) -> np.ndarray:
        return self.series("tension_N")

    def stats(self) -> RunStats:
        """The solver's step-resolved statistics when the writer closed the file, otherwise the
        same quantities from the recorded frames (frame-resolved)."""
        raw = json.loads(self.end_meta.get("stats", "{}")) if self.end_meta else {}
        names = RunStats.__dataclass_fields__
        if raw:
            return RunStats(**{k: v for k, v in raw.items() if k in names})
        st = RunStats()
        if self.scalars:
            T = self.series("tension_star")
            st.steps, st.t_star = int(self.scalars[-1]["step"]), float(self.scalars[-1]["t_star"])
            st.tension_min_star, st.tension_max_star = float(T.min()), float(T.max())
        return st

    def frames(self) -> Iterator[Frame]:
        """Every recorded frame in order. A frame whose geometry was decimated away carries the
        geometry of the latest frame before it that has one (replay holds the shape)."""
        geo: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        n_spans = self.info.geometry.n_rows  # every conductor's spans
        empty = np.zeros((0, 3))
        pending: Frame | None = None  # held back one message: the last frame's geometry comes after it
        for topic, log_time, payload in _messages(self.path, {fmt.TOPIC_GEOMETRY, fmt.TOPIC_SCALARS}):
            if topic == fmt.TOPIC_GEOMETRY:
                geo = _geometry(payload, n_spans, empty)
                if pending is not None and fmt.t_ns(pending.t_s) == log_time:
                    pending = dataclasses.replace(
                        pending, cable_xyz=geo[0], string_pivot_xyz=geo[1], string_end_xyz=geo[2]
                    )
                continue
            if pending is not None:
                yield pending
                pending = None
            if geo is None:
                continue  # no geometry yet (cannot happen with files this writer made)
            pending = _frame(payload, geo)
        if pending is not None:
            yield pending

    def geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] (k,), cable positions (k, N, M + 1, 3) [m]) of the frames that carry geometry."""
        times, cables = [], []
        for _, log_time, payload in _messages(self.path, {fmt.TOPIC_GEOMETRY}):
            cable, _, _ = _geometry(payload, self.info.geometry.n_rows, np.zeros((0, 3)))
            times.append(log_time * 1e-9)
            cables.append(cable)
        return np.array(times), np.array(cables)

    def describe_end(self) -> str:
        """One line: how the recording ends."""
        last = f"t = {self.scalars[-1]['t_s']:.4g} s" if self.scalars else "no frame"
        if self.truncated:
            why = (
                "its end is cut or damaged after the writer closed it"
                if self.footer
                else "the writer never closed the file"
            )
            return f"truncated: {why} ({self.problem}); data up to {last} recovered"
        if self.status == "complete":
            return f"complete, ends at {last}"
        return f"{self.status} at {last}: {self.end_meta.get('error', '')}"


# -- reading ------------------------------------------------------------------------------------
def _frame(m: dict[str, Any], geo: tuple[np.ndarray, np.ndarray, np.ndarray]) -> Frame:
    """A Frame of a scalars message (as a dict) and the geometry it carries. Older recordings may lack
    y_drift_star (read as NaN), work_in_J and damping_loss_J (read as 0), the tower loads (None); a run without
    [torsion] has no twist (None)."""
    kw = {k: float(m[k]) for k in mcap_scalars.DOUBLES[:6]}
    kw["y_drift_star"] = float(m.get("y_drift_star", math.nan))
    kw |= {k: float(m.get(k, 0.0)) for k in mcap_scalars.DOUBLES_LATE}
    kw |= {k: np.asarray(m.get(k, []), dtype=float) for k in mcap_scalars.REPEATED}
    kw |= {k: np.asarray(m[k], dtype=float) for k in mcap_scalars.SECTIONS if k in m}  # lines of sections
    if mcap_scalars.TOWERS[0] in m:  # absent in recordings made before tower loads existed: None
        kw["tower_load_N"] = np.array([m[k] for k in mcap_scalars.TOWERS], dtype=float).T
    if mcap_scalars.CLEARANCE[0] in m:  # a line of several conductors
        kw["clearance_m"] = np.asarray(m[mcap_scalars.CLEARANCE[0]], dtype=float)
    if mcap_scalars.SPACERS in m:  # with interphase spacers
        kw["spacer_force_N"] = np.asarray(m[mcap_scalars.SPACERS], dtype=float)
    if mcap_scalars.TWIST[0] in m:  # a run with [torsion]
        kw["twist_deg"] = np.array([m[k] for k in mcap_scalars.TWIST], dtype=float)
    cable, pivots, ends = geo
    return Frame(
        step=int(m["step"]), slack=bool(m["slack"]), cable_xyz=cable, string_pivot_xyz=pivots, string_end_xyz=ends, **kw
    )


def _decoder(channel: Channel, schema: Schema | None):
    """bytes -> message of a channel: /gallop/scalars as a dict (protobuf, format 2, or JSON, format 1),
    others as the protobuf message of the class built from the file's own schema."""
    if channel.message_encoding != "protobuf" or schema is None:
        return json.loads
    parse = mcap_scalars.message_class(schema.name, schema.data).FromString
    if channel.topic == fmt.TOPIC_SCALARS:
        return lambda data: mcap_scalars.to_dict(parse(data))
    return parse


def _geometry(msg: Any, n_spans: int, empty: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cable (N, P, 3), string pivots, string ends) of a /gallop/geometry SceneUpdate."""
    spans: dict[int, np.ndarray] = {}
    pivots, ends = empty, empty
    for ent in msg.entities:
        pts = np.array([(p.x, p.y, p.z) for p in ent.lines[0].points], dtype=float).reshape(-1, 3)
        if ent.id.startswith("cable/span_"):
            spans[int(ent.id.rsplit("_", 1)[1])] = pts
        elif ent.id == "strings":
            pivots, ends = pts[0::2].copy(), pts[1::2].copy()
    return np.stack([spans[k + 1] for k in range(n_spans)]), pivots, ends


def _check_file(path: Path) -> None:
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not a recording")
    size = path.stat().st_size
    if size == 0:
        raise InputError(f"{path}: empty file (0 bytes), not a recording")
    with path.open("rb") as fh:
        head = fh.read(8)
    if len(head) < 8 and head == MCAP_MAGIC[: len(head)]:
        raise InputError(f"{path}: truncated before the recording header was written ({size} bytes); nothing to read")
    if head != MCAP_MAGIC:
        raise InputError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")


def _records(path: Path, state: dict) -> Iterator[Any]:
    """Records in file order; stops quietly at a cut-off end and notes it in `state`."""
    with path.open("rb") as fh:
        try:
            for rec in StreamReader(fh, validate_crcs=True).records:
                if isinstance(rec, Footer):
                    state["footer"] = True
                elif isinstance(rec, DataEnd):
                    state["data_end"] = True
                yield rec
        except (EndOfFile, EOFError):
            state["problem"] = "the file ends inside a record"
        except (McapError, ValueError, OSError) as exc:  # a damaged tail
            state["problem"] = str(exc) or type(exc).__name__
        except Exception as exc:  # struct.error and friends from a partial record  # noqa: BLE001
            state["problem"] = f"{type(exc).__name__}: {exc}"


def _messages(path: Path, topics: set[str]) -> Iterator[tuple[str, int, Any]]:
    """(topic, log_time, decoded message) of the messages on `topics`, in file order."""
    schemas: dict[int, Schema] = {}
    decoders: dict[int, tuple[str, Any]] = {}
    for rec in _records(path, {}):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel) and rec.topic in topics:
            decoders[rec.id] = rec.topic, _decoder(rec, schemas.get(rec.schema_id))
        elif isinstance(rec, Message) and rec.channel_id in decoders:
            topic, decode = decoders[rec.channel_id]
            yield topic, rec.log_time, decode(rec.data)


def open_recording(path: str | Path) -> Recording:
    """Read a recording's metadata and scalars (one pass); raise InputError on anything unusable."""
    path = Path(path)
    _check_file(path)
    state: dict[str, Any] = {"footer": False, "data_end": False, "problem": ""}
    meta: dict[str, dict[str, str]] = {}
    schemas: dict[int, Schema] = {}
    channels: dict[int, ChannelCount] = {}
    decode_scalars = None
    scalars: list[dict[str, Any]] = []
    geometry_times: list[int] = []
    n_records = 0
    for rec in _records(path, state):
        n_records += 1
        if isinstance(rec, Metadata):
            meta.setdefault(rec.name, dict(rec.metadata))
            if rec.name == fmt.META_RECORDING:
                _check_version(path, rec.metadata)
        elif isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel) and rec.id not in channels:
            schema = schemas.get(rec.schema_id)
            channels[rec.id] = ChannelCount(rec.topic, schema.name if schema else "", rec.message_encoding)
            if rec.topic == fmt.TOPIC_SCALARS and fmt.META_RECORDING in meta:
                _check_scalars_schema(path, channels[rec.id].schema)
                decode_scalars = _decoder(rec, schema)
        elif isinstance(rec, Message) and rec.channel_id in channels:
            ch = channels[rec.channel_id]
            ch.messages += 1
            if ch.topic == fmt.TOPIC_SCALARS and decode_scalars is not None:
                scalars.append(decode_scalars(rec.data))
            elif ch.topic == fmt.TOPIC_GEOMETRY:
                geometry_times.append(rec.log_time)
    # complete: the data section's end, the summary after it and the footer were read, and the closing
    # magic bytes after them (a file missing only its last byte has a footer but no end)
    truncated = not (state["footer"] and state["data_end"]) or bool(state["problem"])
    if n_records == 0 and state["problem"]:  # the magic bytes were right (checked above)
        raise InputError(f"{path}: truncated before the recording header was written ({state['problem']})")
    if fmt.META_RECORDING not in meta or fmt.META_RUN not in meta:
        if truncated and not channels:
            raise InputError(f"{path}: truncated before the recording header was written; nothing to read")
        topics = ", ".join(sorted({c.topic for c in channels.values()})) or "none"
        raise InputError(f"{path}: an MCAP file but not a gallop recording (no gallop metadata; topics: {topics})")
    run = meta[fmt.META_RUN]
    try:
        info = fmt.run_info_from_json(run["run_info"], run["geometry"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: damaged gallop.run metadata (missing or bad {exc})") from None
    return Recording(
        path=path,
        recording_meta=meta[fmt.META_RECORDING],
        run_meta=run,
        end_meta=meta.get(fmt.META_END),
        info=info,
        truncated=truncated,
        problem=state["problem"] or ("no MCAP footer" if not state["footer"] else "no data end" if truncated else ""),
        channels={c.topic: c for c in channels.values()},
        scalars=scalars,
        geometry_times_ns=geometry_times,
        footer=state["footer"],
    )


def _check_version(path: Path, meta: dict[str, str]) -> None:
    if meta.get("format") != fmt.FORMAT:
        raise InputError(f"{path}: gallop.recording metadata names format {meta.get('format')!r}, not {fmt.FORMAT}")
    try:
        version = int(meta.get("format_version", ""))
    except ValueError:
        raise InputError(f"{path}: bad format_version {meta.get('format_version')!r} in gallop.recording") from None
    if version > fmt.FORMAT_VERSION:
        raise InputError(
            f"{path}: recording format version {version} is newer than this gallop reads "
            f"(up to {fmt.FORMAT_VERSION}); upgrade gallop to read it"
        )


def _check_scalars_schema(path: Path, name: str) -> None:
    version = fmt.scalars_schema_version(name)
    if version is None:
        raise InputError(f"{path}: channel {fmt.TOPIC_SCALARS} has schema {name!r}, expected {fmt.SCALARS_SCHEMA_NAME}")
    if version > fmt.FORMAT_VERSION:
        raise InputError(
            f"{path}: scalars schema {name} is newer than this gallop reads ({fmt.SCALARS_SCHEMA_NAME}); upgrade gallop"
        )
