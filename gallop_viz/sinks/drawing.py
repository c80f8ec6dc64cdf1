"""What the viewers draw, shared by the Rerun and Viser sinks: colours, tower shapes, the ground,
a camera that shows the whole line, and the exaggeration of small motions for display.

Everything is in the drawing frame of MODEL.md section 7 (metres, z up, x along the line).
Only `LineGeometry` and `Frame` are read, so a replayed recording draws exactly like a live run.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from solver import Frame, LineGeometry

CABLE_RGB = (25, 70, 170)
SLACK_RGB = (225, 45, 30)  # the cable while it is slack (T <= 0)
STRING_RGB = (20, 140, 60)
TOWER_RGB = (110, 110, 120)
ARM_RGB = (70, 70, 80)
GROUND_RGB = (150, 175, 120)

#: Drawing choices [m]: half-width of a tower's footprint and its peak above the cross-arm.
TOWER_FOOT_HALF_M = 3.0
TOWER_PEAK_M = 3.0


def tower_segments(g: LineGeometry) -> np.ndarray:
    """Line segments (K, 2, 3) of lattice-like towers: four legs from a square footprint on the
    ground to a peak above the cross-arm, a mast to the arm, and two horizontal braces."""
    segs = []
    h = TOWER_FOOT_HALF_M
    for base, top in zip(g.tower_base, g.tower_top, strict=True):
        peak = top + [0.0, 0.0, TOWER_PEAK_M]
        for dx in (-h, h):
            for dy in (-h, h):
                segs.append((base + [dx, dy, 0.0], peak))
        for frac in (0.35, 0.7):
            z = base[2] + frac * (peak[2] - base[2])
            r = h * (1.0 - frac)
            ring = [top * [1, 1, 0] + [sx * r, sy * r, z] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            segs.extend((ring[i], ring[(i + 1) % 4]) for i in range(4))
    return np.asarray(segs, dtype=np.float64)


def arm_segments(g: LineGeometry) -> np.ndarray:
    """Cross-arm segments (N + 1, 2, 3)."""
    return np.asarray(g.cross_arms, dtype=np.float64)


def ground_rect(g: LineGeometry, margin_m: float = 40.0) -> tuple[np.ndarray, np.ndarray]:
    """The ground as a strip under the line: (4, 3) corners and (2, 3) triangle indices."""
    x0, x1 = -margin_m, g.length_m + margin_m
    y = margin_m
    z = g.ground_z
    verts = np.array([[x0, -y, z], [x1, -y, z], [x1, y, z], [x0, y, z]], dtype=np.float64)
    return verts, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


def home_camera(g: LineGeometry, distance: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """(eye position, look-at point) from which the whole line is in view: from the side and a
    little above, looking slightly along the line so the near span shows its sag. `distance` is
    in units of the line's length (0.9 fits a 3:2 view with a 45-degree field of view)."""
    length = g.length_m
    centre = np.array([0.5 * length, 0.0, 0.4 * g.ground_z])
    direction = np.array([-0.3, -1.0, 0.12])
    eye = centre + distance * length * direction / np.linalg.norm(direction)
    return eye, centre


def tower_close_up(g: LineGeometry, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(eye, look-at) close to tower k (default: the middle one), showing its string and the
    cable ends either side."""
    k = g.n_spans // 2 if k is None else k
    target = g.tower_top[k] - [0.0, 0.0, 0.5 * g.string_length_m + 2.0]
    return target + [-14.0, -38.0, 6.0], target


def strings_segments(frame: Frame) -> np.ndarray:
    """Suspension strings (K, 2, 3): pivot on the cross-arm to the clamp holding the cable (one per
    suspension tower; strain towers hold the cable directly)."""
    return np.stack([frame.string_pivot_xyz, frame.string_end_xyz], axis=1)


def chord_x(g: LineGeometry, n_points: int) -> np.ndarray:
    """x of the straight chords between the attachment points, (N, n_points) [m]: the reference
    for exaggerating the cable's motion along the line."""
    s = np.linspace(0.0, 1.0, n_points)
    x = g.tower_top[:, 0]
    return x[:-1, None] + (x[1:] - x[:-1])[:, None] * s[None, :]


def exaggerate_cable(cable_xyz: np.ndarray, x_ref: np.ndarray, horizontal: float) -> np.ndarray:
    """Cable points with the along-line displacement from the chord multiplied by `horizontal`
    (the 2-D model's x-motion is centimetres on a 320 m span). Vertical scaling is applied to the
    whole scene by the viewer, not here."""
    if horizontal == 1.0:
        return cable_xyz
    out = cable_xyz.copy()
    out[..., 0] = x_ref + horizontal * (cable_xyz[..., 0] - x_ref)
    return out


def exaggerate_strings(frame: Frame, horizontal: float) -> np.ndarray:
    """String segments with the clamp's offset along the line multiplied by `horizontal`."""
    segs = strings_segments(frame)
    if horizontal == 1.0 or segs.size == 0:
        return segs
    segs = segs.copy()
    segs[:, 1, 0] = segs[:, 0, 0] + horizontal * (segs[:, 1, 0] - segs[:, 0, 0])
    return segs


# -- a line of several conductors --------------------------------------------------------------------
#: The phases' colours, in the order of the scenario's [[conductor]] entries (then again); earth wires dark grey.
PHASE_RGB = ((25, 70, 170), (140, 50, 160), (0, 130, 120), (120, 90, 30), (60, 110, 200), (170, 60, 110))
EARTH_WIRE_RGB = (55, 55, 60)
CLEARANCE_RGB = (230, 0, 130)  # the segment joining the closest pair of conductors
#: An earth wire is drawn this much thinner than a phase.
EARTH_WIRE_WIDTH = 0.5


def conductor_rgb(g: LineGeometry, c: int) -> tuple[int, int, int]:
    """The colour of conductor c (from 0) of the line: CABLE_RGB on a line of one, else the phases' colours in
    turn (earth wires skipped) and EARTH_WIRE_RGB for the earth wires."""
    if not g.conductors:
        return CABLE_RGB
    if g.conductors[c].earth_wire:
        return EARTH_WIRE_RGB
    phase = sum(not p.earth_wire for p in g.conductors[:c])
    return PHASE_RGB[phase % len(PHASE_RGB)]


def conductor_width(g: LineGeometry, c: int) -> float:
    """The width of conductor c's line relative to a phase's: EARTH_WIRE_WIDTH for an earth wire, else 1."""
    return EARTH_WIRE_WIDTH if g.conductors and g.conductors[c].earth_wire else 1.0


def row_names(g: LineGeometry) -> list[tuple[str, str]]:
    """(conductor, span) path parts of each row of a frame's cable_xyz: ("", "span_01") on a line of one
    conductor, ("A", "span_01") ... on a line of several."""
    names = [c.name for c in g.conductors] or [""]
    return [(names[c], f"span_{k + 1:02d}") for c, k in zip(g.row_conductor, g.row_span, strict=True)]


def closest_pair(
    cable: np.ndarray, g: LineGeometry, distance_m: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The closest pair of conductors in frames' cables (B, R, P, 3): per frame its index in `clearance.pairs`
    (B,), its distance (B,) [m], where it is (B, 2) as (span, segment) on the pair's first conductor, and its
    two closest points (B, 2, 3) [m] (`solver.run.clearance.pair_clearance`). Given the frames' distances of
    every pair `distance_m` (B, pairs) (`FrameBatch.clearance_m`), the closest points are computed for the
    closest pair alone (a tenth of the work on a line of five conductors)."""
    from solver.run.clearance import pair_clearance, pairs

    if distance_m is None:
        dist, where, ends = pair_clearance(cable, g)
        best = np.argmin(dist, axis=1)
        f = np.arange(len(best))
        return best, dist[f, best], where[f, best], ends[f, best]
    distance_m = np.asarray(distance_m, dtype=float)
    best = np.argmin(distance_m, axis=1)
    n, pp = g.n_spans, pairs(g)
    dist, where, ends = np.empty(len(best)), np.zeros((len(best), 2), dtype=np.int64), np.empty((len(best), 2, 3))
    for p in np.unique(best).tolist():
        i, j = pp[p]
        frames = np.flatnonzero(best == p)
        two = np.concatenate([cable[frames, i * n : (i + 1) * n], cable[frames, j * n : (j + 1) * n]], axis=1)
        d, w, e = pair_clearance(two, replace(g, conductors=(g.conductors[i], g.conductors[j])))
        dist[frames], where[frames], ends[frames] = d[:, 0], w[:, 0], e[:, 0]
    return best, dist, where, ends


TRAIL_RGB = (235, 120, 20)  # the galloping-ellipse trail of each span's worst point
WIND_RGB = (40, 150, 210)


def exaggerate_y(xyz: np.ndarray, factor: float) -> np.ndarray:
    """Points with their out-of-plane displacement y (from the towers' plane y = 0) multiplied by
    `factor` (galloping's sideways motion and the wind's blow-out, made visible on a long line)."""
    if factor == 1.0:
        return xyz
    out = np.array(xyz, dtype=float, copy=True)
    out[..., 1] *= factor
    return out


def scenario_lines(info) -> list[tuple[str, str]]:
    """The scenario's key numbers as (label, value) pairs, SI units (and the wind, if any)."""
    spans = getattr(info.geometry, "span_lengths_m", None)
    if spans is not None and not np.all(np.asarray(spans) == spans[0]):
        span_text = f"{info.n_spans} spans of {min(spans):g}-{max(spans):g} m"
    else:
        span_text = f"{info.n_spans} x {info.span_m:g} m"
    rows = [("scenario", info.scenario_name), ("spans", span_text)]
    if getattr(info, "sections", ()):
        rows.append(("tension sections", str(len(info.sections))))
        for k, sec in enumerate(info.sections):
            rows.append((f"section {k + 1}", f"spans {sec.first_span + 1}-{sec.first_span + sec.n_spans}, "
                         f"static {sec.static_tension_N:.0f} N"))  # fmt: skip
    else:
        rows += [("sag", f"{info.sag_m:g} m"), ("static tension", f"{info.static_tension_N:.1f} N")]
    rows += [
        ("string length", f"{info.string_length_m:g} m"),
        ("tension bound", f"{info.tension_bound_N:.1f} N"),
        ("scheme", f"{info.scheme}, {info.cells_per_span} cells/span"),
        ("time step", f"{info.dt_s * 1e3:.4g} ms (c dt/ds <= {info.cfl_max:.3f})"),
        ("simulated", f"{info.t_end_s:.4g} s, a frame every {info.every_steps} steps"),
    ]
    u = float(getattr(info, "wind_speed_m_s", 0.0))
    if u > 0:
        rows.append(("wind", f"{u:g} m/s across the line (+y)"))
        name = getattr(info, "conductor", "")
        if name:
            rows.append(("conductor", name))
    return rows


def wind_arrow(info) -> tuple[np.ndarray, np.ndarray, str] | None:
    """(origin, vector, label) of the wind arrow drawn at the line's start (a RunInfo's mean wind),
    pointing +y with a length of 5 m per m/s (upwind of the line, at the attachment level); None
    without wind."""
    u = float(getattr(info, "wind_speed_m_s", 0.0))
    if not u > 0:
        return None
    length = 5.0 * u
    origin = np.array([-20.0, -length - 10.0, 5.0])
    return origin, np.array([0.0, length, 0.0]), f"wind {u:g} m/s"


# -- Rerun's exaggeration and its camera on one span ---------------------------------------------------
#: `auto` exaggeration: the run's largest displacement from rest is drawn as this fraction of the span.
AUTO_FRACTION = 0.1
#: ... but never more than this, nor so much that the drawn sag passes AUTO_SAG_FRACTION of the span.
AUTO_MAX = 50.0
AUTO_SAG_FRACTION = 0.5
#: Displacements below this fraction of the sag count as "at rest": then `auto` draws true size.
AT_REST_FRACTION = 0.01
#: The 3-D view's vertical field of view assumed to frame a span [deg], and the margin around it.
VIEW_FOV_DEG = 45.0
FRAME_MARGIN = 1.15
#: Elevation of the camera that looks across the line (above the horizontal) [deg].
ACROSS_ELEVATION_DEG = 8.0
#: ... and over conductors side by side (spread wider across the line than up), which it would see one behind
#: the other from that low.
ABOVE_ELEVATION_DEG = 30.0


def exaggerate_scene(xyz: np.ndarray, vertical: float, out_of_plane: float) -> np.ndarray:
    """Points as Viser draws them with its sliders "Vertical x" (the whole scene's z scaled about
    z = 0, the attachment level) and "Out-of-plane x" (`exaggerate_y`): the scale (1, out_of_plane,
    vertical) about the origin, which Rerun applies as a `Transform3D` (`scene_scale`)."""
    out = exaggerate_y(xyz, out_of_plane)
    if vertical != 1.0:
        out = np.array(out, dtype=float, copy=True)
        out[..., 2] *= vertical
    return out


def scene_scale(vertical: float, out_of_plane: float) -> tuple[float, float, float]:
    """The (x, y, z) scale that is `exaggerate_scene` (x, along the line, stays true)."""
    return (1.0, float(out_of_plane), float(vertical))


def span_sags_m(info) -> np.ndarray:
    """Static mid-span sag of every span [m] (recordings without them: every span sags sag_m)."""
    return np.asarray(info.span_sags_m or (info.sag_m,) * info.n_spans, dtype=float)


def rest_shape_m(info, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """The line at rest in still air, (y0 (R, 1), z0 (R, P)) [m] for the R rows of a frame's cable_xyz and P
    points a span: each conductor's attachment offset plus D_k Y0*(s), the static shape of its span."""
    from solver.model.statics import static_Y

    g = info.geometry
    off = g.row_offset_m if g is not None else np.zeros((info.n_spans, 3))
    z0 = off[:, 2:3] + span_sags_m(info)[:, None] * static_Y(np.linspace(0.0, 1.0, n_points))[None, :]
    return off[:, 1:2], z0


def displacement_from_rest_m(info, cable_xyz: np.ndarray) -> np.ndarray:
    """Each row's (span's) largest distance from its rest position in still air [m], (..., R), of cables
    (..., R, P, 3): sqrt((y - y0)^2 + (z - z0)^2) with `rest_shape_m` (as the summary's largest displacement;
    the wind's blow-out counts, as `exaggerate_y` scales it too)."""
    xyz = np.asarray(cable_xyz, dtype=float)
    y0, z0 = rest_shape_m(info, xyz.shape[-2])
    return np.hypot(xyz[..., 1] - y0, xyz[..., 2] - z0).max(axis=-1)


def nice_floor(x: float) -> float:
    """The largest of 1, 2, 5, 10, 20, 50, ... that is <= x (at least 1): a factor easy to read."""
    if not x > 1.0:
        return 1.0
    decade = 10.0 ** np.floor(np.log10(x))
    return float(max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= x * (1 + 1e-12)))


def expected_amplitude_m(info, initial_m: float) -> tuple[float, str]:
    """(largest displacement from rest to expect [m], where it comes from) before a run's motion is
    known: the initial displacement from rest, and with wind at least half the REA/Davison single-loop
    ellipse's major axis (1.25 D + 0.3048 m: the design envelope of a galloping sag-D span)."""
    amplitude, source = float(initial_m), f"initial displacement {initial_m:.3g} m"
    if float(getattr(info, "wind_speed_m_s", 0.0)) > 0:
        from solver.model.ellipses import rea_single_loop

        half_rea = 0.5 * rea_single_loop(float(max(span_sags_m(info)))).major_m
        if half_rea > amplitude:
            amplitude, source = half_rea, f"wind: half the REA single-loop major axis, {half_rea:.3g} m"
    return amplitude, source


def auto_exaggeration(span_m: float, sag_m: float, amplitude_m: float) -> float:
    """The `auto` factor: AUTO_FRACTION x span / amplitude, at most AUTO_MAX and at most what draws
    the sag as AUTO_SAG_FRACTION of the span, rounded down to 1, 2 or 5 x 10^n; 1 for a line at rest
    (amplitude below AT_REST_FRACTION of the sag)."""
    if not amplitude_m > AT_REST_FRACTION * sag_m:
        return 1.0
    k = min(AUTO_FRACTION * span_m / amplitude_m, AUTO_MAX, AUTO_SAG_FRACTION * span_m / sag_m)
    return nice_floor(k)


def span_camera(
    g: LineGeometry,
    k: int,
    sag_m: float,
    amplitude_m: float,
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
    elevation_deg: float = ACROSS_ELEVATION_DEG,
) -> tuple[np.ndarray, np.ndarray]:
    """(eye, look-at) [m, drawn frame] framing span k (from 0) whole, looking across the line (from
    -y, upwind, `elevation_deg` above the horizontal): the span's chord and the drawn band from `amplitude_m`
    above the attachments to `amplitude_m` below its sag fill a VIEW_FOV_DEG view (square, FRAME_MARGIN around)."""
    sx, _, sz = scale
    a, b = g.tower_top[k], g.tower_top[k + 1]
    top = sz * (max(a[2], b[2]) + amplitude_m)
    bottom = sz * (min(a[2], b[2]) - sag_m - amplitude_m)
    target = np.array([0.5 * sx * (a[0] + b[0]), 0.0, 0.5 * (top + bottom)])
    half = 0.5 * max(sx * abs(b[0] - a[0]), top - bottom)
    distance = FRAME_MARGIN * half / np.tan(np.radians(0.5 * VIEW_FOV_DEG))
    e = np.radians(elevation_deg)
    return target + distance * np.array([0.0, -np.cos(e), np.sin(e)]), target


class WorstSections:
    """The cross-section each span is watched at on a line of several conductors (the viewers' orbit views): the
    point of the span where some conductor's vertical peak-to-peak so far is largest (mid-span until then).
    `update(xyz)` with frames' cables (B, R, P, 3) returns that point after each frame (B, N); `point` (N,)."""

    def __init__(self, g: LineGeometry, n_points: int) -> None:
        self.g = g
        self.zmin: np.ndarray | None = None  # (R, P) each point's lowest and highest z so far
        self.zmax: np.ndarray | None = None
        self.point = np.full(g.n_spans, (n_points - 1) // 2)
        self.rows = [np.flatnonzero(g.row_span == k) for k in range(g.n_spans)]  # each span's rows

    def update(self, xyz: np.ndarray) -> np.ndarray:
        z = xyz[..., 2]
        lo, hi = np.minimum.accumulate(z, axis=0), np.maximum.accumulate(z, axis=0)
        if self.zmin is not None:
            np.minimum(lo, self.zmin, out=lo)
            np.maximum(hi, self.zmax, out=hi)
        self.zmin, self.zmax = lo[-1].copy(), hi[-1].copy()
        spread = hi - lo  # (B, R, P)
        out = np.empty((len(xyz), self.g.n_spans), dtype=np.int64)
        for k, rows in enumerate(self.rows):
            out[:, k] = np.argmax(spread[:, rows].max(axis=1), axis=1)
        self.point = out[-1].copy()
        return out


#: The empirical galloping ellipses' colours in the orbit views: REA/Davison, Toye, CIGRE TB 322.
ELLIPSE_RGB = {"rea": (230, 180, 40), "toye": (90, 180, 240), "cigre": (190, 110, 240)}


SPACER_RGB = (235, 235, 235)  # interphase spacers


def spacer_segments(info, cable: np.ndarray) -> np.ndarray:
    """The interphase spacers (`RunInfo.spacers`) as segments (..., S, 2, 3) [m] of cables (..., R, P, 3): each end
    on its conductor's row of the spacer's span, at its position along the span (linear between the points)."""
    g, spacers = info.geometry, getattr(info, "spacers", ())
    cable = np.asarray(cable, dtype=float)
    out = np.empty((*cable.shape[:-3], len(spacers), 2, 3))
    names = [c.name for c in g.conductors]
    lengths = g.row_lengths_m
    last = cable.shape[-2] - 1
    for k, sp in enumerate(spacers):
        for e, name in enumerate((sp.a, sp.b)):
            row = names.index(name) * g.n_spans + sp.span - 1
            u = min(max(sp.position_m / lengths[row], 0.0), 1.0) * last
            i = min(int(u), last - 1)
            w = u - i
            out[..., k, e, :] = (1.0 - w) * cable[..., row, i, :] + w * cable[..., row, i + 1, :]
    return out
