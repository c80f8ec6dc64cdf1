"""The gallop MCAP recording format: topics, schemas, metadata records (documented for users in
recordings/README.md). Shared by the writer (`recording.sink`) and the reader (`recording.reader`).

Log times are *simulated* time in nanoseconds (t = 0 at the start of the run); the wall-clock
creation time is in the `gallop.recording` metadata.

Topics
    /gallop/static    foxglove.SceneUpdate (protobuf), once at t = 0: towers, cross-arms, ground
    /gallop/geometry  foxglove.SceneUpdate (protobuf) at the geometry cadence (at most 10 a simulated
                      second by default, or every N-th frame) and at the last frame: one LineStrip
                      entity per span `cable/span_K`, and `strings` (a LineList of pivot -> lower end
                      pairs) when the line has inner supports
    /gallop/scalars   every frame: protobuf `gallop.v2.Scalars` (`recording.scalars`) in version 2;
                      JSON texts with the same keys, schema `gallop.Scalars.v1`, in version 1; the
                      tower loads (fields 16-18) came later in version 2 (older files: None)
Metadata records (all values are strings; JSON where noted)
    gallop.recording  format, format_version, created_utc, versions (JSON), command (JSON)
    gallop.run        run_info (JSON RunInfo without geometry), geometry (JSON LineGeometry),
                      scenario_toml (the effective scenario: `gallop run` on it re-runs the case),
                      scenario (JSON of the same), overrides (JSON), geometry_every (N) or
                      geometry_hz (the display cadence)
    gallop.end        status (complete | interrupted | failed), error, frames, geometry_frames,
                      last_t_s, stats (JSON RunStats in SI) -- written when the run ends; a file
                      without it (and without MCAP footer) was cut off by a kill or a crash

Versions: 1 (JSON scalars; the goldens in recordings/golden/), 2 (protobuf scalars). Files written
since the MCAP writer moved to the Foxglove SDK are still version 2: the same topics, schemas and
messages (the protobuf runtime encodes what gallop's own encoder wrote), only the chunking and the
default compression (lz4) differ, which every MCAP reader handles. The reader takes versions 1 and 2
and refuses a newer one (or a newer `gallop.vN.Scalars`).
"""

from __future__ import annotations

import dataclasses
import json
import platform
import sys

import numpy as np

from solver import LineGeometry, RunInfo
from solver.run.frames import ConductorInfo, ConductorPlace, SectionInfo, SpacerInfo

FORMAT = "gallop-mcap"
#: Bump when a reader of the previous version would misread a file; readers refuse newer files.
FORMAT_VERSION = 2
PROFILE = "gallop"

TOPIC_STATIC = "/gallop/static"
TOPIC_GEOMETRY = "/gallop/geometry"
TOPIC_SCALARS = "/gallop/scalars"

META_RECORDING = "gallop.recording"
META_RUN = "gallop.run"
META_END = "gallop.end"

#: The /gallop/scalars protobuf message (`mcap_scalars`); version 1 files have JSON texts with the
#: same keys under the JSON schema `gallop.Scalars.v1`.
SCALARS_SCHEMA_NAME = f"gallop.v{FORMAT_VERSION}.Scalars"
SCALARS_SCHEMA_NAME_V1 = "gallop.Scalars.v1"


def scalars_schema_version(name: str) -> int | None:
    """N of a scalars schema named `gallop.vN.Scalars` (protobuf, N >= 2) or `gallop.Scalars.v1`
    (JSON); None for any other name."""
    if name == SCALARS_SCHEMA_NAME_V1:
        return 1
    head, _, tail = name.partition(".v")
    number, _, last = tail.partition(".")
    if head == "gallop" and last == "Scalars" and number.isdigit() and int(number) >= 2:
        return int(number)
    return None


#: Frame/LineGeometry array fields (stored as nested lists in JSON).
GEOMETRY_ARRAYS = ("tower_base", "tower_top", "cross_arms")
#: ... and those that may be None (lines of several tension sections; absent in older recordings).
OPTIONAL_GEOMETRY_ARRAYS = ("span_lengths_m", "strain")


def t_ns(t_s: float) -> int:
    """Log time of a frame: simulated time in integer nanoseconds."""
    return int(round(t_s * 1e9))


def t_ns_array(t_s: np.ndarray) -> np.ndarray:
    """`t_ns` of many times at once (int64; np.rint rounds half to even, as round does)."""
    return np.rint(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)


def versions() -> dict[str, str]:
    """Versions of the packages that shaped a recording (importlib.metadata: imported here, as a
    reader does not need it)."""
    from importlib import metadata as importlib_metadata

    out = {"python": platform.python_version()}
    for pkg in ("gallop", "numpy", "scipy", "foxglove-sdk", "mcap", "protobuf"):
        try:
            out[pkg] = importlib_metadata.version(pkg)
        except importlib_metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    out["platform"] = f"{sys.platform}-{platform.machine()}"
    return out


def run_info_to_json(info: RunInfo) -> tuple[str, str]:
    """(RunInfo without geometry, LineGeometry) as JSON texts; floats round-trip exactly."""
    fields = {f.name: getattr(info, f.name) for f in dataclasses.fields(info) if f.name != "geometry"}
    g = info.geometry
    geo = {f.name: getattr(g, f.name) for f in dataclasses.fields(g)}
    for k in GEOMETRY_ARRAYS + OPTIONAL_GEOMETRY_ARRAYS:
        geo[k] = None if geo[k] is None else np.asarray(geo[k]).tolist()
    fields["sections"] = [dataclasses.asdict(sec) for sec in info.sections]
    fields["conductors"] = [dataclasses.asdict(c) for c in info.conductors]
    fields["spacers"] = [dataclasses.asdict(s) for s in info.spacers]
    fields["sheddings"] = [dataclasses.asdict(s) for s in info.sheddings]
    geo["conductors"] = [dataclasses.asdict(c) for c in g.conductors]
    return json.dumps(fields), json.dumps(geo)


def run_info_from_json(info_text: str, geometry_text: str) -> RunInfo:
    """Inverse of run_info_to_json. Unknown keys (from a later minor addition) are ignored; fields
    with a default (added later, e.g. the wind fields) take it when an older file lacks them."""
    geo = json.loads(geometry_text)
    kw = {
        f.name: geo[f.name]
        for f in dataclasses.fields(LineGeometry)
        if f.name in geo or f.default is dataclasses.MISSING
    }
    for k in GEOMETRY_ARRAYS:
        kw[k] = np.asarray(kw[k], dtype=float)
    if kw.get("span_lengths_m") is not None:
        kw["span_lengths_m"] = np.asarray(kw["span_lengths_m"], dtype=float)
    if kw.get("strain") is not None:
        kw["strain"] = np.asarray(kw["strain"], dtype=bool)
    kw["conductors"] = tuple(ConductorPlace(**c) for c in kw.get("conductors", ()))
    geometry = LineGeometry(**kw)
    raw = json.loads(info_text)
    if "span_sags_m" in raw:
        raw["span_sags_m"] = tuple(raw["span_sags_m"])
    for k in ("static_tower_load_N", "static_tower_load_wind_N"):  # ((V, L, T), ...): JSON gave lists
        if k in raw:
            raw[k] = tuple(tuple(x) for x in raw[k])
    raw["sections"] = tuple(SectionInfo(**{**sec, "spans_m": tuple(sec["spans_m"])}) for sec in raw.get("sections", ()))
    raw["conductors"] = tuple(ConductorInfo(**c) for c in raw.get("conductors", ()))
    raw["spacers"] = tuple(SpacerInfo(**s) for s in raw.get("spacers", ()))
    if raw.get("sheddings"):  # the solver's shedding imports scipy: only for a recording that has them
        from solver.run.shedding_run import SheddingInfo

        raw["sheddings"] = tuple(SheddingInfo(**{k: tuple(v) if isinstance(v, list) else v for k, v in s.items()})
                                 for s in raw["sheddings"])  # fmt: skip
    else:
        raw["sheddings"] = ()
    fields = [f for f in dataclasses.fields(RunInfo) if f.name != "geometry"]
    missing = [f.name for f in fields if f.name not in raw and f.default is dataclasses.MISSING]
    if missing:
        raise KeyError(", ".join(missing))
    return RunInfo(**{f.name: raw[f.name] for f in fields if f.name in raw}, geometry=geometry)
