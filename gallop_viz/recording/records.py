"""A batch of frames as MCAP message records, in one compiled pass (the MCAP sink's hot path).

For each frame in order: its finiteness is checked (time, tension, energy, cable, string ends,
support pulls; the first frame that fails ends the pass), then - where `geo` says so - a
/gallop/geometry record holding its foxglove.SceneUpdate (`mcap_scene.scene`), then a
/gallop/scalars record holding its gallop.v2.Scalars (`mcap_scalars.message`), written straight into
the open chunk of `McapWriter` (`reserve` / `commit`): no per-message bytes objects, no copies.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gallop_viz.recording import scalars as mcap_scalars
from gallop_viz.recording.scene import frame_bound, scene
from gallop_viz.recording.writer import RECORD_HEAD, put_head

_EXP = np.uint64(0x7FF0000000000000)


def batch_bound(b: int, consts: np.ndarray, cable_shape: tuple, n_strings: int, n_sections: int) -> int:
    """A bound on the bytes `write_frames` writes for b frames."""
    n_spans, n_pts = cable_shape[1:3]
    per = 2 * RECORD_HEAD + frame_bound(consts, n_spans, n_pts, n_strings) + mcap_scalars.bound(n_strings, n_sections)
    return b * per


def write_frames(out, o, geo, ns, values, cable, pivots, ends, swing, pull, sections, consts, bounds, ids, sequence):
    """Records of the frames into out[o:] (see the module docstring). values (B, 11): step, slack, then
    mcap_scalars' DOUBLES + DOUBLES_LATE (`mcap_sink._values`); ids = (geometry channel, scalars
    channel); sequence: each channel's next sequence number by channel id (`McapWriter.sequence`),
    advanced. Returns (end offset, records' channels, log times and offsets, index of the first
    non-finite frame or -1). The float arrays go to the compiled pass as they are (their bits are
    viewed there): one call of few arguments a batch."""
    b = len(ns)
    rec = np.empty((3, b + int(np.count_nonzero(geo))), dtype=np.int64)
    sec = np.zeros((b, 2, 0)) if sections is None else sections
    f64 = [np.ascontiguousarray(a, dtype=float) for a in (values, cable, pivots, ends, swing, pull, sec)]
    end, n, bad = _write(out, o, geo, ns, *f64, consts, bounds, ids[0], ids[1], sequence, rec)
    return end, rec[0, :n], rec[1, :n], rec[2, :n], bad


@njit(cache=True)
def _finite(x):  # pragma: no cover - compiled
    """x: float64 bits, any shape; all finite."""
    flat = x.ravel()
    for i in range(flat.shape[0]):
        if flat[i] & _EXP == _EXP:
            return False
    return True


@njit(cache=True)
def _write(
    out, o, geo, ns, values, cable, pivots, ends, swing, pull, sections, consts, bounds, geo_id, sc_id, sequence, rec
):  # pragma: no cover - compiled
    v, cb, pb, eb = values.view(np.uint64), cable.view(np.uint64), pivots.view(np.uint64), ends.view(np.uint64)
    sw, pl, sec = swing.view(np.uint64), pull.view(np.uint64), sections.view(np.uint64)
    n = 0
    h = RECORD_HEAD
    for f in range(ns.shape[0]):
        d = v[f, 2:]  # the doubles' bits
        ok = _finite(d[0:1]) and _finite(d[2:5]) and _finite(cb[f]) and _finite(eb[f]) and _finite(pl[f])
        if not ok:
            return o, n, f
        if geo[f]:
            size = scene(out[o + h :], ns[f], cb[f], pb[f], eb[f], consts, bounds)
            put_head(out[o:], geo_id, sequence[geo_id], ns[f], size)
            rec[0, n], rec[1, n], rec[2, n] = geo_id, ns[f], o
            sequence[geo_id] += 1
            n += 1
            o += h + size
        step, slack = np.int64(values[f, 0]), values[f, 1] != 0.0
        size = mcap_scalars.message(out[o + h :], step, d, slack, sw[f], pl[f], sec[f])
        put_head(out[o:], sc_id, sequence[sc_id], ns[f], size)
        rec[0, n], rec[1, n], rec[2, n] = sc_id, ns[f], o
        sequence[sc_id] += 1
        n += 1
        o += h + size
    return o, n, -1
