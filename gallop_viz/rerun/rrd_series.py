"""Tension and cable shapes from an .rrd file written by gallop's Rerun sink (for `gallop compare`).

Reads `tension/horizontal` (Scalars [N], float64), a [torsion] run's `twist/max_deg` and `twist/mid_deg`
(Scalars [deg]) and `world/span_KK/cable` (LineStrips3D,
float32 in Rerun, so positions agree with an MCAP recording to ~1e-5 m) on the `sim_time`
timeline. .rrd has no long-term compatibility promise: MCAP stays the record of truth.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from solver.errors import InputError

_SPAN = re.compile(r"^/?world/span_(\d+)/cable$")


def _times_ns(column) -> np.ndarray:
    import pyarrow as pa

    return np.asarray(column.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=np.int64)


#: The twist's series of a [torsion] run (`gallop_viz.rerun.twist`), in `Series.twist` column order.
TWIST_PATHS = ("twist/max_deg", "twist/mid_deg")


def read_rrd_columns(
    path: Path,
) -> tuple[dict[int, float], dict[int, dict[int, np.ndarray]], tuple[dict[int, float], dict[int, float]]]:
    """({sim_time ns: tension N}, {span k: {sim_time ns: (M + 1, 3) points}}, ({sim_time ns: twist deg}, ...) of
    TWIST_PATHS (empty without them))."""
    from rerun.chunk import RrdReader

    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir() or path.stat().st_size == 0:
        raise InputError(f"{path}: {'is a directory' if path.is_dir() else 'empty file'}, not a recording")
    try:
        chunks = RrdReader(str(path)).stream().to_chunks()
    except Exception as exc:  # noqa: BLE001 - rerun raises plain exceptions for bad files
        raise InputError(f"{path}: not a readable .rrd file ({str(exc).splitlines()[0][:120]})") from None
    tension: dict[int, float] = {}
    spans: dict[int, dict[int, np.ndarray]] = {}
    twist: tuple[dict[int, float], dict[int, float]] = ({}, {})
    for ch in chunks:
        if ch.is_static or "sim_time" not in ch.timeline_names:
            continue
        path_ = ch.entity_path.lstrip("/")
        rb = ch.to_record_batch()
        names = rb.schema.names
        scalar = {"tension/horizontal": tension, TWIST_PATHS[0]: twist[0], TWIST_PATHS[1]: twist[1]}.get(path_)
        if scalar is not None and "Scalars:scalars" in names:
            t = _times_ns(rb.column(names.index("sim_time")))
            vals = rb.column(names.index("Scalars:scalars")).to_pylist()
            scalar.update({int(ti): float(v[0]) for ti, v in zip(t, vals, strict=True) if v})
        elif (m := _SPAN.match(path_)) and "LineStrips3D:strips" in names:
            t = _times_ns(rb.column(names.index("sim_time")))
            strips = rb.column(names.index("LineStrips3D:strips")).to_pylist()
            target = spans.setdefault(int(m.group(1)), {})
            for ti, s in zip(t, strips, strict=True):
                if s:
                    target[int(ti)] = np.asarray(s[0], dtype=float)
    return tension, spans, twist


def read_rrd_series(
    path: Path,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(t [s], tension [N], geometry times [s], cable (k, N, M + 1, 3) [m] or None, twist (n, 2) [deg] at the
    times t or None): the fields of `analysis.compare.Series` (this module does not import compare)."""
    tension, spans, twist_by_t = read_rrd_columns(path)
    if not tension:
        raise InputError(f"{path}: holds no tension/horizontal series on sim_time (not written by gallop?)")
    t_ns = np.array(sorted(tension))
    cable = None
    geo_t = np.zeros(0)
    if spans:
        common = sorted(set.intersection(*(set(v) for v in spans.values())))
        if common:
            keys = sorted(spans)
            cable = np.array([[spans[k][t] for k in keys] for t in common])
            geo_t = np.array(common) * 1e-9
    twist = None
    if all(twist_by_t) and all(t in d for d in twist_by_t for t in t_ns.tolist()):
        twist = np.array([[d[t] for d in twist_by_t] for t in t_ns.tolist()])
    return t_ns * 1e-9, np.array([tension[t] for t in t_ns]), geo_t, cable, twist
