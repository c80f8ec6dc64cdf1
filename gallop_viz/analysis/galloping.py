"""Galloping engineering outputs from the frames: amplitudes, the galloping ellipse, loops, onset.

A `GallopingSink` watches a run (live or replayed) and reports what a line engineer asks of a
galloping study. Everything is measured in the cross-section plane (y across the line, +y
downwind; z up) of MODEL.md section 7, from `Frame.cable_xyz`:

- **Peak-to-peak amplitude** of a point: the extent of its trajectory in a direction theta,
  max_t p - min_t p with p = y cos(theta) + z sin(theta), tracked for N_DIRECTIONS directions in
  [0, pi) at every frame. Vertical = theta 90 deg, horizontal = theta 0; the *total* amplitude is
  the largest extent over all directions (the major axis of the galloping ellipse; with 36
  directions it is under-estimated by at most 1 - cos(2.5 deg) = 0.1 %). Per span: the largest of
  each over the span's points and where it occurs, as distance along the chord from the span's
  first tower [m].
- **Worst point** of a span: its point of largest total amplitude; its (y, z) trajectory is the
  **galloping ellipse** (drawn as a trail in the viewers, saved as a PNG by `--ellipse-png`).
- **Windows**: "final" = the last FINAL_FRACTION of the run's time, "early" = the first
  EARLY_FRACTION.
- **Loops**: the dominant number of half-waves of the motion in the final window: the
  displacement relative to its mean shape over the window, d(t, s), is projected on
  sin(n pi s), n = 1..MAX_LOOPS (s in [0, 1] along the span); the n with the largest
  sum_t |a_n(t)|^2 wins, reported with its share of the motion's mean square (Parseval).
- **Onset time** (only when the motion grows, final amplitude > GROWTH_RATIO x early amplitude):
  the first time the worst point is ONSET_FRACTION x (final amplitude / 2) away from its mean
  position over the final window, i.e. the first time it reaches half of the final
  semi-amplitude.
- **Peak tension**: the largest horizontal tension, its ratio to the static tension, and the
  largest conductor tension at the clamps H |dr/dx| (end segments of each span), which is what
  the rated tensile strength is compared with.
- **String swing** from the strings' geometry: the largest angle from vertical, and its
  components along (x) and across (y) the line.

The trajectories are kept (float32, thinned by two whenever HISTORY_MAX frames are held), so a
long run costs bounded memory; the extents and tension/swing peaks see every frame. The sink works on
batches of frames (`write_batch`, numpy over the batch's arrays; `write` is a batch of one). The
viewers' trails are `gallop_viz.analysis.trails`, the PNG figure `gallop_viz.analysis.galloping_plot`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gallop_viz.analysis.history import History
from gallop_viz.analysis.span_table import GROWTH_RATIO, TINY_M, SpanGalloping, span_text, write_span_table
from gallop_viz.sinks.base import FoldingSink
from solver import RunInfo, RunStats
from solver.run.batch import FrameBatch
from solver.run.frames import section_label

N_DIRECTIONS = 36
HISTORY_MAX = 2000
FINAL_FRACTION = 0.25
EARLY_FRACTION = 0.1
ONSET_FRACTION = 0.5
MAX_LOOPS = 12
#: Frames of small batches held and folded at once (the numpy calls of a fold cost ~0.5 ms whatever its size).
FOLD_FRAMES = 64
#: A line of more spans than this gets the WORST_SPANS largest span lines in the summary, not one a span.
MAX_SPAN_LINES = 10
WORST_SPANS = 5


def wind_of(info: RunInfo) -> dict:
    """The wind/conductor fields of a RunInfo (defaults where a solver does not set them)."""
    return {
        "wind_speed_m_s": float(getattr(info, "wind_speed_m_s", 0.0)),
        "air_density_kg_m3": float(getattr(info, "air_density_kg_m3", 1.225)),
        "conductor_diameter_m": float(getattr(info, "conductor_diameter_m", 0.0)),
        "rated_strength_N": float(getattr(info, "rated_strength_N", 0.0)),
        "conductor": str(getattr(info, "conductor", "")),
        "aero_set": str(getattr(info, "aero_set", "")),
        "damping_ratio": float(getattr(info, "damping_ratio", 0.0)),
    }


def directions(n: int = N_DIRECTIONS) -> np.ndarray:
    """(n, 2) unit vectors (cos, sin) of theta = k pi / n in the (y, z) plane."""
    theta = np.arange(n) * math.pi / n
    return np.stack([np.cos(theta), np.sin(theta)], axis=1)


def extent(traj: np.ndarray, dirs: np.ndarray | None = None) -> tuple[float, float, float]:
    """(vertical, horizontal, total) peak-to-peak extent of a (T, 2) trajectory in (y, z) [m]."""
    dirs = directions() if dirs is None else dirs
    if len(traj) == 0:
        return 0.0, 0.0, 0.0
    p = traj @ dirs.T  # (T, D)
    ext = p.max(axis=0) - p.min(axis=0)
    return float(ext[len(dirs) // 2]), float(ext[0]), float(ext.max())


def dominant_loops(d: np.ndarray, max_loops: int = MAX_LOOPS) -> tuple[int, float]:
    """Dominant sine mode of a span's displacement d (T, P, 2) about its mean shape, points
    uniform in s in [0, 1]: (n, share of the mean square in that mode); (0, 0) without motion."""
    n_pts = d.shape[1]
    s = np.linspace(0.0, 1.0, n_pts)
    n_max = max(1, min(max_loops, (n_pts - 1) // 4))
    wts = np.full(n_pts, s[1] - s[0]) if n_pts > 1 else np.zeros(1)  # the trapezoidal rule's weights
    wts[[0, -1]] *= 0.5
    rows = np.moveaxis(d, 1, 0).reshape(n_pts, -1)  # (P, T x 2): each point's motion, contiguous
    total = float(np.einsum("ij,ij->i", rows, rows) @ wts)
    if not total > 0.0:
        return 0, 0.0
    modes = np.sin(np.arange(1, n_max + 1)[:, None] * math.pi * s[None, :]) * wts  # (n, P)
    # every mode's amplitude over time at once (einsum's own loop: a BLAS product with threads was 5-50x
    # slower for these shapes on a busy 2-core machine)
    a = 2.0 * np.einsum("np,pk->nk", modes, rows)
    power = 0.5 * np.sum(a * a, axis=1)
    k = int(np.argmax(power))
    return k + 1, float(power[k]) / total


def projection_extremes(dirs: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest y cos(theta) + z sin(theta) over the frames of a batch, for each direction
    (cos, sin) of dirs (D, 2) and each point of y, z (B, M): (D, M) each. One direction at a time, so
    the (B, M) projections stay in cache (all D at once is a D x B x M array, 3x slower here)."""
    y, z = np.ascontiguousarray(y, dtype=float), np.ascontiguousarray(z, dtype=float)
    lo, hi = np.empty((len(dirs), y.shape[1])), np.empty((len(dirs), y.shape[1]))
    p, q = np.empty_like(y), np.empty_like(z)
    for d, (c, s) in enumerate(dirs):
        np.multiply(y, c, out=p)
        np.multiply(z, s, out=q)
        p += q
        p.min(axis=0, out=lo[d])
        p.max(axis=0, out=hi[d])
    return lo, hi


def clamp_tensions(cable: np.ndarray, span_tension_N: np.ndarray) -> np.ndarray:
    """Largest conductor tension at the clamps of each frame, (B,) [N]: each span's horizontal tension
    (B, N) times |segment| / |dx| of its two end segments (cable (B, N, P, 3)); nan in a frame where an
    end segment has no length along the line."""
    seg = np.stack([cable[:, :, 1] - cable[:, :, 0], cable[:, :, -1] - cable[:, :, -2]], axis=2)  # (B, N, 2, 3)
    dx = np.abs(seg[..., 0])
    length = np.sqrt(seg[..., 0] ** 2 + seg[..., 1] ** 2 + seg[..., 2] ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        clamp = (span_tension_N[:, :, None] * (length / dx)).max(axis=(1, 2), initial=0.0)
    return np.where((dx > 0.0).all(axis=(1, 2)), clamp, math.nan)


def string_swings(pivots: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Largest swing of the strings from vertical, along the line (x) and across it (y) [deg] of each
    frame, (B, 3), from pivots and lower ends (B, K, 3); -1 without strings."""
    if pivots.shape[1] == 0:
        return np.full((len(pivots), 3), -1.0)
    r = ends - pivots
    down = np.maximum(-r[..., 2], 1e-12)
    swing = np.arctan2(np.hypot(r[..., 0], r[..., 1]), down)
    along, across = np.arctan2(np.abs(r[..., 0]), down), np.arctan2(np.abs(r[..., 1]), down)
    return np.degrees(np.stack([swing, along, across], axis=2).max(axis=1))


class GallopingSink(FoldingSink):
    """Collects the galloping outputs of a run; `results()` and `lines()` after (or during) it."""

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.wind = wind_of(info)
        self._dirs = directions()
        self._sin = self._dirs[:, 1, None, None]
        #: extremes over time of each point's projections (D, N, P); while every y so far is exactly 0
        #: only z's extremes (N, P) are kept: the projections are then sin(theta) z (sin >= 0), whose
        #: extremes are sin(theta) times z's, the same bits (rounding is monotonic)
        self._pmin: np.ndarray | None = None
        self._pmax: np.ndarray | None = None
        self._zmin: np.ndarray | None = None
        self._zmax: np.ndarray | None = None
        self.history = History(HISTORY_MAX)
        self.history.reserve(info.n_steps // max(info.every_steps, 1) + 2)  # the run's frames, about
        self.start(FOLD_FRAMES)
        self._peak = [0.0, 0.0]  # tension [N], its time [s]
        self._clamp = 0.0
        self._swings = [0.0, 0.0, 0.0]  # from vertical, along, across [deg]

    def _take(self, batch: FrameBatch) -> None:
        """Fold a batch into the extremes, the history and the peaks (numpy over the batch)."""
        b = len(batch)
        cable = np.asarray(batch.cable_xyz, dtype=float)  # (B, N, P, 3)
        n_spans, n_pts = cable.shape[1:3]
        yz = cable[..., 1:3]
        if self._pmin is None and not yz[..., 0].any():
            z = cable[..., 2]
            lo, hi = z.min(axis=0), z.max(axis=0)
            if self._zmin is None:
                self._zmin, self._zmax = lo, hi
            else:
                np.minimum(self._zmin, lo, out=self._zmin)
                np.maximum(self._zmax, hi, out=self._zmax)
        else:
            lo, hi = projection_extremes(self._dirs, cable[..., 1].reshape(b, -1), cable[..., 2].reshape(b, -1))
            lo, hi = lo.reshape(-1, n_spans, n_pts), hi.reshape(-1, n_spans, n_pts)
            if self._pmin is None and self._zmin is not None:  # the in-plane frames before
                self._pmin, self._pmax = self._sin * self._zmin, self._sin * self._zmax
            if self._pmin is None:
                self._pmin, self._pmax = lo, hi
            else:
                np.minimum(self._pmin, lo, out=self._pmin)
                np.maximum(self._pmax, hi, out=self._pmax)
        self.history.extend(batch.t_s, yz)
        tension = batch.tension_N
        j = int(np.argmax(tension))  # the first frame of the batch at its largest tension
        if tension[j] > self._peak[0]:
            self._peak = [float(tension[j]), float(batch.t_s[j])]
        if self.info.sections and batch.section_tension_N is not None:
            counts = [sec.n_spans for sec in self.info.sections]
            spans = np.repeat(np.asarray(batch.section_tension_N, dtype=float), counts, axis=1)
        else:
            spans = np.repeat(tension[:, None], n_spans, axis=1)
        clamp = clamp_tensions(cable, spans)
        clamp = clamp[clamp == clamp]  # not nan: every end segment has a length along the line
        if clamp.size:
            self._clamp = max(self._clamp, float(clamp.max()))
        swings = string_swings(np.asarray(batch.string_pivot_xyz, float), np.asarray(batch.string_end_xyz, float))
        self._swings = [max(a, float(x)) for a, x in zip(self._swings, swings.max(axis=0), strict=True)]

    def _extents(self) -> np.ndarray | None:
        """Peak-to-peak extent of each point's projections so far, (D, N, P); None before a frame."""
        self._fold()
        if self._pmin is not None:
            return self._pmax - self._pmin
        if self._zmin is not None:
            return self._sin * self._zmax - self._sin * self._zmin
        return None

    @property
    def peak_tension_N(self) -> float:
        """The largest horizontal tension of the frames [N] (0 before the first)."""
        self._fold()
        return self._peak[0]

    @property
    def peak_tension_t_s(self) -> float:
        self._fold()
        return self._peak[1]

    @property
    def peak_clamp_N(self) -> float:
        """The largest conductor tension at the clamps, H |dr/dx| of the end segments [N]."""
        self._fold()
        return self._clamp

    @property
    def swing_deg(self) -> float:
        self._fold()
        return self._swings[0]

    @property
    def swing_along_deg(self) -> float:
        self._fold()
        return self._swings[1]

    @property
    def swing_across_deg(self) -> float:
        self._fold()
        return self._swings[2]

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        self._fold()
        self.stats = stats

    # -- results ------------------------------------------------------------------------------------
    @property
    def moves_out_of_plane(self) -> bool:
        self._fold()
        return self._pmin is not None and float(np.max(self._pmax[0] - self._pmin[0])) > TINY_M

    def span_points(self) -> np.ndarray:
        """Distance of each output point from its span's first tower along the chord [m], (N, P)."""
        n_pts = self._extents().shape[2]
        return self.info.geometry.row_lengths_m[:, None] * np.linspace(0.0, 1.0, n_pts)[None, :]

    def trajectories(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (T,) [s], kept (y, z) of every point (T, N, P, 2) [m])."""
        self._fold()
        return self.history.t.copy(), self.history.yz.astype(float)

    def windows(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Boolean masks of the early and final windows over times t."""
        t0, t1 = float(t[0]), float(t[-1])
        early = t <= t0 + EARLY_FRACTION * (t1 - t0)
        final = t >= t1 - FINAL_FRACTION * (t1 - t0)
        return early, final

    def results(self) -> list[SpanGalloping]:
        """Per-span results; empty before the first frame."""
        ext = self._extents()  # (D, N, P)
        if ext is None:
            return []
        total = ext.max(axis=0)
        vert, horiz = ext[len(self._dirs) // 2], ext[0]
        x = self.span_points()
        t, yz = self.history.t, self.history.yz  # float32: each piece taken out as float below
        early, final = self.windows(t)
        kept = slice(int(np.argmax(final)), len(t))  # the final window: the last frames
        out = []
        for k in range(total.shape[0]):
            i = int(np.argmax(total[k]))
            iv, ih = int(np.argmax(vert[k])), int(np.argmax(horiz[k]))
            traj = yz[:, k, i].astype(float)
            early_m, final_m = extent(traj[early], self._dirs)[2], extent(traj[final], self._dirs)[2]
            loops, share = (0, 0.0)
            if final_m > TINY_M and final.sum() > 2:
                span = yz[kept, k].astype(float)
                loops, share = dominant_loops(span - span.mean(axis=0))
            onset = None
            if final_m > TINY_M and final_m > GROWTH_RATIO * early_m:
                centre = traj[final].mean(axis=0)
                far = np.linalg.norm(traj - centre, axis=1) >= ONSET_FRACTION * 0.5 * final_m
                onset = float(t[int(np.argmax(far))]) if far.any() else None
            out.append(
                SpanGalloping(
                    span=k % self.info.geometry.n_spans + 1,
                    conductor=self.info.conductors[k // self.info.n_spans].name if self.info.conductors else "",
                    vertical_m=float(vert[k, iv]),
                    vertical_at_m=float(x[k, iv]),
                    horizontal_m=float(horiz[k, ih]),
                    horizontal_at_m=float(x[k, ih]),
                    total_m=float(total[k, i]),
                    total_at_m=float(x[k, i]),
                    worst_index=i,
                    early_m=early_m,
                    final_m=final_m,
                    loops=loops,
                    loops_share=share,
                    onset_s=onset,
                )
            )
        return out

    def lines(self, stats: RunStats | None = None, table_path: str | Path | None = None) -> list[str]:
        """Summary lines (the summary's 13-character labels): wind, per-span galloping (with wind only; on a
        line of more than MAX_SPAN_LINES spans the WORST_SPANS largest, every span written to table_path
        when given), peak tension ratios, string swing from vertical."""
        if not self.frames:
            return []
        info, w = self.info, self.wind
        out = []
        if w["wind_speed_m_s"] > 0:
            parts = [f"{w['wind_speed_m_s']:g} m/s across the line (+y), air {w['air_density_kg_m3']:g} kg/m3"]
            if w["conductor"]:
                parts.append(f"conductor {w['conductor']}")
            if w["conductor_diameter_m"] > 0:
                parts.append(f"d = {1e3 * w['conductor_diameter_m']:.1f} mm")
            if w["aero_set"]:
                parts.append(f"aerodynamics {w['aero_set']}")
            parts.append(f"damping ratio {100 * w['damping_ratio']:.2f} %")
            out.append("wind         " + ", ".join(parts))
        if w["wind_speed_m_s"] > 0 or self.moves_out_of_plane:  # not for a plain vertical release in still air
            out.extend(self._span_lines(table_path))
        peak, ratio = self._peak_and_ratio(stats)
        clamp = max(self.peak_clamp_N, peak)
        txt = f"{peak:.1f} N horizontal{ratio}; at the clamps {clamp:.1f} N"
        if w["rated_strength_N"] > 0:
            txt += f" = {100 * clamp / w['rated_strength_N']:.1f} % of the rated strength {w['rated_strength_N']:.0f} N"
        out.append("peak tension " + txt)
        if info.n_spans > 1 and self.swing_across_deg > 0:
            out.append(
                f"string swing {self.swing_deg:.2f} deg from vertical at most "
                f"(along the line {self.swing_along_deg:.2f} deg, across {self.swing_across_deg:.2f} deg)"
            )
        return out

    def _span_lines(self, table_path: str | Path | None) -> list[str]:
        results = self.results()
        shown = results
        if len(results) > MAX_SPAN_LINES:
            shown = sorted(results, key=lambda r: -r.total_m)[:WORST_SPANS]
        out = ["galloping    " + span_text(r) for r in shown]
        if len(shown) < len(results):
            rest = len(results) - len(shown)
            where = "gallop run --csv PATH writes every span to PATH.spans.csv (an existing one: --overwrite)"
            if table_path is not None:
                write_span_table(results, table_path)
                where = f"every span in {table_path}"
            out.append(f"galloping    the {len(shown)} largest of {len(results)} spans above; {rest} more: {where}")
        return out

    def _peak_and_ratio(self, stats: RunStats | None) -> tuple[float, str]:
        """The peak horizontal tension [N] and its ratio text: against the static tension of the section it
        occurs in (a line of several tension sections has one static tension each)."""
        info = self.info
        peak = self.peak_tension_N
        secs = info.sections
        if secs:
            his = list(stats.section_tension_max_N) if stats is not None else []
            if len(his) != len(secs):
                return peak, ""  # which section the frames' peak is in is not known here
            k = int(np.argmax(his))
            peak = max(peak, his[k])
            return peak, f" ({section_label(secs[k], k)}) = {peak / secs[k].static_tension_N:.3f} x its static"
        if stats is not None and stats.tension_max_star * info.T_ref_N > peak:
            peak = stats.tension_max_star * info.T_ref_N
        return peak, f" = {peak / info.static_tension_N:.3f} x static"
