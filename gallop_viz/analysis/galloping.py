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
long run costs bounded memory; the extents and tension/swing peaks see every frame.
"""

from __future__ import annotations

import argparse
import math
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from gallop_viz.analysis import galloping_nb
from gallop_viz.sinks.base import Sink
from solver import Frame, RunInfo, RunStats
from solver.errors import InputError
from solver.run.frames import stacked_fields

N_DIRECTIONS = 36
HISTORY_MAX = 2000
FINAL_FRACTION = 0.25
EARLY_FRACTION = 0.1
GROWTH_RATIO = 2.0
ONSET_FRACTION = 0.5
MAX_LOOPS = 12
#: Motion below this peak-to-peak amplitude [m] counts as none (no loops, no onset).
TINY_M = 1e-6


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
    total = float(np.sum(d * d, axis=(0, 2)) @ wts)
    if not total > 0.0:
        return 0, 0.0
    modes = np.sin(np.arange(1, n_max + 1)[:, None] * math.pi * s[None, :]) * wts  # (n, P)
    a = 2.0 * np.einsum("np,tpc->ntc", modes, d)  # every mode's amplitude over time at once
    power = 0.5 * np.sum(a * a, axis=(1, 2))
    k = int(np.argmax(power))
    return k + 1, float(power[k]) / total


@dataclass(frozen=True)
class SpanGalloping:
    """One span's results (amplitudes peak-to-peak [m], positions [m] from the span's first tower)."""

    span: int
    vertical_m: float
    vertical_at_m: float
    horizontal_m: float
    horizontal_at_m: float
    total_m: float
    total_at_m: float
    worst_index: int
    early_m: float
    final_m: float
    loops: int
    loops_share: float
    onset_s: float | None

    @property
    def trend(self) -> str:
        if self.final_m < TINY_M:
            return "none"
        if self.final_m > GROWTH_RATIO * self.early_m:
            return "grows"
        if self.final_m * GROWTH_RATIO < self.early_m:
            return "decays"
        return "steady"


class _History:
    """Thinned (t, yz) history: at most `cap` entries, every other one dropped when full."""

    def __init__(self, cap: int) -> None:
        self.cap, self.stride, self._n = cap, 1, 0
        #: (t, yz) pairs: one list, changed by single operations, so a Ctrl-C or SIGTERM that lands in
        #: `append` cannot leave more times than positions
        self.entries: list[tuple[float, np.ndarray]] = []

    @property
    def t(self) -> list[float]:
        return [t for t, _ in self.entries]

    @property
    def yz(self) -> list[np.ndarray]:
        return [yz for _, yz in self.entries]

    def append(self, t: float, yz: np.ndarray) -> None:
        if self._n % self.stride == 0:
            self.entries.append((t, yz.astype(np.float32)))
            if len(self.entries) > self.cap:
                self.entries = self.entries[::2]
                self.stride *= 2
        self._n += 1


class GallopingSink(Sink):
    """Collects the galloping outputs of a run; `results()` and `lines()` after (or during) it.
    `png_path`: save the galloping-ellipse figure there at the end of the run."""

    def __init__(self, png_path: str | Path | None = None, announce: bool = False, batch: int = 64) -> None:
        self.batch = batch
        self._pending: list[Frame] = []
        self.png_path = Path(png_path) if png_path else None
        if self.png_path is not None:
            if self.png_path.is_dir():
                raise InputError(f"--ellipse-png {self.png_path} is a directory, give a file name")
            if not self.png_path.parent.exists():
                raise InputError(f"--ellipse-png {self.png_path}: folder {self.png_path.parent} does not exist")
        self.announce = announce
        self.frames = 0

    def begin(self, info: RunInfo) -> None:
        self.info = info
        self.wind = wind_of(info)
        self._dirs = directions()
        self._pmin: np.ndarray | None = None
        self._pmax: np.ndarray | None = None
        self.history = _History(HISTORY_MAX)
        self.frames = 0
        self._pending = []
        self._peak = [0.0, 0.0]  # tension [N], its time [s]
        self._clamp = 0.0
        self._swings = [0.0, 0.0, 0.0]  # from vertical, along, across [deg]
        self.first: Frame | None = None
        self.last: Frame | None = None
        self.saved: Path | None = None

    def write(self, f: Frame) -> None:
        """Frames are taken `batch` at a time (`_take`); every result below takes the ones held back."""
        self._pending.append(f)
        if self.first is None:
            self.first = f
        self.last = f
        self.frames += 1
        if len(self._pending) >= self.batch:
            self._take()

    def _take(self) -> None:
        """Fold the frames held back into the extremes, the history and the peaks."""
        frames, self._pending = self._pending, []
        if not frames:
            return
        cable, pivots, ends = stacked_fields(frames, ("cable_xyz", "string_pivot_xyz", "string_end_xyz"))
        cable = cable.astype(float, copy=False)  # (B, N, P, 3)
        b, n_spans, n_pts = cable.shape[:3]
        yz = cable[..., 1:3]  # (B, N, P, 2)
        p = np.matmul(self._dirs, np.swapaxes(yz.reshape(b, -1, 2), 1, 2)).reshape(b, len(self._dirs), n_spans, n_pts)
        lo, hi = p.min(axis=0), p.max(axis=0)
        if self._pmin is None:
            self._pmin, self._pmax = lo, hi
        else:
            np.minimum(self._pmin, lo, out=self._pmin)
            np.maximum(self._pmax, hi, out=self._pmax)
        for f, yz_f in zip(frames, yz, strict=True):
            self.history.append(f.t_s, yz_f)
        tension = np.array([f.tension_N for f in frames], dtype=float)
        j = int(np.argmax(tension))  # the first frame of the batch at its largest tension
        if tension[j] > self._peak[0]:
            self._peak = [float(tension[j]), float(frames[j].t_s)]
        if self.info.sections and frames[0].section_tension_N is not None:
            counts = [sec.n_spans for sec in self.info.sections]
            spans = np.repeat(np.array([f.section_tension_N for f in frames], dtype=float), counts, axis=1)
        else:
            spans = np.repeat(tension[:, None], n_spans, axis=1)
        pivots = pivots.astype(float, copy=False).reshape(b, -1, 3)
        ends = ends.astype(float, copy=False).reshape(b, -1, 3)
        clamp, swings = galloping_nb.batch_extremes(np.ascontiguousarray(cable), pivots, ends, spans)
        clamp = clamp[clamp == clamp]  # not nan: every end segment has a length along the line
        if clamp.size:
            self._clamp = max(self._clamp, float(clamp.max()))
        self._swings = [max(a, float(x)) for a, x in zip(self._swings, swings.max(axis=0), strict=True)]

    @property
    def peak_tension_N(self) -> float:
        """The largest horizontal tension of the frames [N] (0 before the first)."""
        self._take()
        return self._peak[0]

    @property
    def peak_tension_t_s(self) -> float:
        self._take()
        return self._peak[1]

    @property
    def peak_clamp_N(self) -> float:
        """The largest conductor tension at the clamps, H |dr/dx| of the end segments [N]."""
        self._take()
        return self._clamp

    @property
    def swing_deg(self) -> float:
        self._take()
        return self._swings[0]

    @property
    def swing_along_deg(self) -> float:
        self._take()
        return self._swings[1]

    @property
    def swing_across_deg(self) -> float:
        self._take()
        return self._swings[2]

    def end(self, stats: RunStats | None, error: BaseException | None = None) -> None:
        self._take()
        self.stats = stats
        if self.png_path is not None and self.frames:
            from gallop_viz.analysis.galloping_plot import save_ellipse_png

            save_ellipse_png(self, self.png_path)
            self.saved = self.png_path
            if self.announce:
                print(f"ellipse      {self.png_path} (galloping ellipse of each span's worst point)")

    # -- results ------------------------------------------------------------------------------------
    @property
    def moves_out_of_plane(self) -> bool:
        self._take()
        return self._pmin is not None and float(np.max(self._pmax[0] - self._pmin[0])) > TINY_M

    def span_points(self) -> np.ndarray:
        """Distance of each output point from its span's first tower along the chord [m], (N, P)."""
        self._take()
        n_spans, n_pts = self._pmin.shape[1:]
        lengths = getattr(self.info.geometry, "span_lengths_m", None)
        if lengths is None:
            lengths = np.full(n_spans, self.info.span_m)
        return np.asarray(lengths, dtype=float)[:, None] * np.linspace(0.0, 1.0, n_pts)[None, :]

    def trajectories(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (T,) [s], kept (y, z) of every point (T, N, P, 2) [m])."""
        self._take()
        entries = list(self.history.entries)
        return np.array([t for t, _ in entries]), np.array([yz for _, yz in entries], dtype=float)

    def windows(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Boolean masks of the early and final windows over times t."""
        t0, t1 = float(t[0]), float(t[-1])
        early = t <= t0 + EARLY_FRACTION * (t1 - t0)
        final = t >= t1 - FINAL_FRACTION * (t1 - t0)
        return early, final

    def results(self) -> list[SpanGalloping]:
        """Per-span results; empty before the first frame."""
        self._take()
        if self._pmin is None:
            return []
        ext = self._pmax - self._pmin  # (D, N, P)
        total = ext.max(axis=0)
        vert, horiz = ext[len(self._dirs) // 2], ext[0]
        x = self.span_points()
        t, yz = self.trajectories()
        early, final = self.windows(t)
        out = []
        for k in range(total.shape[0]):
            i = int(np.argmax(total[k]))
            iv, ih = int(np.argmax(vert[k])), int(np.argmax(horiz[k]))
            traj = yz[:, k, i]
            early_m, final_m = extent(traj[early], self._dirs)[2], extent(traj[final], self._dirs)[2]
            loops, share = (0, 0.0)
            if final_m > TINY_M and final.sum() > 2:
                d = yz[final, k] - yz[final, k].mean(axis=0)
                loops, share = dominant_loops(d)
            onset = None
            if final_m > TINY_M and final_m > GROWTH_RATIO * early_m:
                centre = traj[final].mean(axis=0)
                far = np.linalg.norm(traj - centre, axis=1) >= ONSET_FRACTION * 0.5 * final_m
                onset = float(t[int(np.argmax(far))]) if far.any() else None
            out.append(
                SpanGalloping(
                    span=k + 1,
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

    def lines(self, stats: RunStats | None = None) -> list[str]:
        """Summary lines (the summary's 13-character labels): wind, per-span galloping, peak
        tension ratios, string swing from vertical."""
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
        for r in self.results():
            txt = f"span {r.span}: {r.total_m:.3f} m peak-to-peak at {r.total_at_m:.1f} m"
            if r.horizontal_m > TINY_M:
                txt += (
                    f" (vertical {r.vertical_m:.3f} m at {r.vertical_at_m:.1f} m, "
                    f"horizontal {r.horizontal_m:.3f} m at {r.horizontal_at_m:.1f} m)"
                )
            if r.loops:
                txt += f", {r.loops} loop{'s' if r.loops > 1 else ''} ({100 * r.loops_share:.0f} %)"
            trend = r.trend
            if trend == "grows":
                txt += f", grows: onset t = {r.onset_s:.2f} s" if r.onset_s is not None else ", grows"
            elif trend == "decays":
                txt += f", decays ({r.early_m:.3g} -> {r.final_m:.3g} m)"
            out.append("galloping    " + txt)
        peak = self.peak_tension_N
        if stats is not None and stats.tension_max_star * info.T_ref_N > peak:
            peak = stats.tension_max_star * info.T_ref_N
        clamp = max(self.peak_clamp_N, peak)
        txt = f"{peak:.1f} N horizontal = {peak / info.static_tension_N:.3f} x static; at the clamps {clamp:.1f} N"
        if w["rated_strength_N"] > 0:
            txt += f" = {100 * clamp / w['rated_strength_N']:.1f} % of the rated strength {w['rated_strength_N']:.0f} N"
        out.append("peak tension " + txt)
        if info.n_spans > 1 and self.swing_across_deg > 0:
            out.append(
                f"string swing {self.swing_deg:.2f} deg from vertical at most "
                f"(along the line {self.swing_along_deg:.2f} deg, across {self.swing_across_deg:.2f} deg)"
            )
        return out


# -- `gallop run --ellipse-png PATH` (a RUN_OPTION_MODULES plugin of cli.py) -----------------------
def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ellipse-png",
        metavar="PATH",
        help="save a PNG of each span's galloping ellipse (the (y, z) trajectory of its point of "
        "largest peak-to-peak amplitude) and of that point's motion against time",
    )


def make_sinks(args: argparse.Namespace, info: RunInfo) -> list[Sink]:
    if not getattr(args, "ellipse_png", None):
        return []
    return [GallopingSink(args.ellipse_png, announce=True)]


# -- trails for the viewers -----------------------------------------------------------------------
#: Simulated seconds of motion a viewer's trail shows.
TRAIL_S = 10.0


class Trails:
    """The recent (y, z) path of each span's worst point so far (the point with the largest running
    total peak-to-peak amplitude), for the viewers' galloping-ellipse trails. `update(frame)` at
    every frame; `points()` the trails as (K, 3) arrays [m], one per span (x at the worst point)."""

    def __init__(self, info: RunInfo, trail_s: float = TRAIL_S) -> None:
        dt = max(info.dt_s * info.every_steps, 1e-9)
        self.capacity = int(min(1000, max(16, math.ceil(trail_s / dt))))
        self._dirs = directions()
        self._pmin: np.ndarray | None = None
        self._pmax: np.ndarray | None = None
        self._zmin: np.ndarray | None = None  # while every frame so far had y = 0 exactly
        self._zmax: np.ndarray | None = None
        self._ring: np.ndarray | None = None
        self._n = 0
        #: the last `update_many`'s frames, written into the ring at the next call that reads or writes it
        #: (its batch's history is built from the ring as it was only if that batch asks for its strips)
        self._unwritten: tuple[np.ndarray, int, weakref.ref] | None = None
        self.moving = False  # any out-of-plane motion seen

    def update(self, f: Frame) -> None:
        xyz = np.asarray(f.cable_xyz, dtype=float)
        self._write_ring()
        if self._ring is None:
            self._ring = np.zeros((self.capacity, *xyz.shape))
        self._ring[self._n % self.capacity] = xyz
        self._n += 1
        if self._pmin is None and not xyz[..., 1].any():
            # in the plane so far: the projections are sin(theta) z (theta in [0, pi)), whose
            # extremes are sin(theta) times z's (exactly: rounding is monotonic), so keep z's only
            z = xyz[..., 2]
            if self._zmin is None:
                self._zmin, self._zmax = z.copy(), z.copy()
            else:
                np.minimum(self._zmin, z, out=self._zmin)
                np.maximum(self._zmax, z, out=self._zmax)
            return
        p = self._project(xyz)
        if self._pmin is None:
            self._pmin, self._pmax = p.copy(), p.copy()
            if self._zmin is not None:  # the in-plane frames before this one
                np.minimum(self._pmin, self._sin * self._zmin, out=self._pmin)
                np.maximum(self._pmax, self._sin * self._zmax, out=self._pmax)
        else:
            np.minimum(self._pmin, p, out=self._pmin)
            np.maximum(self._pmax, p, out=self._pmax)
        self.moving = self.moving or bool(np.any(np.abs(xyz[..., 1]) > TINY_M))

    def _project(self, xyz: np.ndarray) -> np.ndarray:
        """Projections y cos(theta) + z sin(theta) of (..., 3) points, (D, ...): one product and one
        sum per element, so the same bits whatever the batch shape (no fused multiply-add)."""
        c = self._dirs[:, 0].reshape(-1, *([1] * (xyz.ndim - 1)))
        s = self._dirs[:, 1].reshape(c.shape)
        return c * xyz[..., 1] + s * xyz[..., 2]

    @property
    def _sin(self) -> np.ndarray:
        return self._dirs[:, 1, None, None]

    def _spread(self) -> np.ndarray:
        """Peak-to-peak extent of each point's projections so far, (D, N, M + 1)."""
        if self._pmin is None:
            return self._sin * self._zmax - self._sin * self._zmin
        return self._pmax - self._pmin

    def worst(self) -> np.ndarray:
        """Index of each span's worst point so far, (N,)."""
        return np.argmax(self._spread().max(axis=0), axis=1)

    def amplitude_m(self) -> np.ndarray:
        """Each span's largest total peak-to-peak amplitude so far [m], (N,)."""
        return self._spread().max(axis=0).max(axis=1)

    def points(self) -> list[np.ndarray]:
        self._write_ring()
        if self._ring is None:
            return []
        k = min(self._n, self.capacity)
        order = (np.arange(self._n - k, self._n)) % self.capacity
        idx = self.worst()
        return [self._ring[order, j, i] for j, i in enumerate(idx)]

    # -- many frames at once (the Rerun sink, at each batch) ------------------------------------------
    def update_many(self, frames: list[Frame], xyz: np.ndarray | None = None) -> Trails.Batch:
        """`update(f)` for each frame in turn (compiled); the batch gives what `moving`,
        `amplitude_m()` and `points()` were after each of them, the same bits
        (tests/test_sinks_trails_batch.py). `xyz`: the frames' cable_xyz stacked, if at hand (read
        until the next update: do not change it before). What the batch gives on request only (the
        extremes after each in-plane frame, the trails' history) is computed when asked for."""
        if xyz is None:
            xyz = np.stack([np.asarray(f.cable_xyz, dtype=float) for f in frames])  # (B, N, P, 3)
        self._write_ring()
        b = len(xyz)
        if self._ring is None:
            self._ring = np.zeros((self.capacity, *xyz.shape[1:]))
        n0 = self._n
        self._n = n0 + b
        # the frames that take the in-plane shortcut: those before the first with a nonzero y
        flat = 0
        zprev = None
        if self._pmin is None:
            zprev = (self._zmin, self._zmax)  # the extremes before the batch (replaced, never changed in place)
            first = xyz[0, ..., 2]
            zmin = first.copy() if self._zmin is None else self._zmin.copy()
            zmax = first.copy() if self._zmax is None else self._zmax.copy()
            flat = Trails._fold_planar(xyz, zmin, zmax)
            if flat:
                self._zmin, self._zmax = zmin, zmax
        n_spans = xyz.shape[1]
        worst = np.zeros((b - flat, n_spans), dtype=np.int64)
        amplitude = np.zeros((b - flat, n_spans))
        moving = np.zeros(b, dtype=bool)
        if flat < b:
            if self._pmin is None:  # the first frame out of the plane: the extremes so far, as `update` has them
                shape = (len(self._dirs), *xyz.shape[1:3])
                self._pmin, self._pmax = np.full(shape, np.inf), np.full(shape, -np.inf)
                if self._zmin is not None:
                    self._pmin, self._pmax = self._sin * self._zmin, self._sin * self._zmax
            rest = np.ascontiguousarray(xyz[flat:])
            # no NaN can arise (finite projections, no overflow): plain min/max (the same values)
            plain = Trails._scan(rest, moving[flat:], TINY_M)
            plain = plain and not (np.isnan(self._pmin).any() or np.isnan(self._pmax).any())
            sweep = Trails._sweep_finite if plain else Trails._sweep
            sweep(rest, np.ascontiguousarray(self._dirs), self._pmin, self._pmax, worst, amplitude)
        moving = np.logical_or.accumulate(moving) | self.moving
        self.moving = bool(moving[-1])
        batch = Trails.Batch(self, moving, xyz, n0, flat, zprev, worst, amplitude)
        self._unwritten = (xyz, n0, weakref.ref(batch))
        return batch

    def _write_ring(self) -> None:
        """Write the last `update_many`'s frames into the ring (first giving its batch, if still
        held, the ring as it was)."""
        if self._unwritten is None:
            return
        xyz, n0, ref = self._unwritten
        self._unwritten = None
        batch = ref()
        if batch is not None:
            batch._history_now()
        b, cap = len(xyz), self.capacity
        keep = min(b, cap)
        start = (n0 + b - keep) % cap  # the slots of frames n0 + b - keep ... n0 + b - 1, wrapping once
        first = min(keep, cap - start)
        self._ring[start : start + first] = xyz[b - keep : b - keep + first]
        self._ring[: keep - first] = xyz[b - keep + first :]

    @staticmethod
    @njit(cache=True)
    def _scan(xyz, moving, tiny):  # pragma: no cover - compiled
        """moving[f] = some |y| > tiny in frame f of xyz (B, N, P, 3); returns whether every |y| and
        |z| is below 1e300 (finite, and their projections cannot overflow)."""
        B, N, P, _ = xyz.shape
        plain = True
        for f in range(B):
            m = False
            for n in range(N):
                for i in range(P):
                    y, z = abs(xyz[f, n, i, 1]), abs(xyz[f, n, i, 2])
                    if not (y < 1e300 and z < 1e300):  # NaN too
                        plain = False
                    if y > tiny:
                        m = True
            moving[f] = m
        return plain

    @staticmethod
    @njit(cache=True)
    def _fold_planar(xyz, zmin, zmax):  # pragma: no cover - compiled
        """z's extremes zmin/zmax (N, P) folded in place over the frames of xyz (B, N, P, 3) up to the
        first one with a nonzero y, which it returns (B if none): as `update` folds them with
        np.minimum/np.maximum, the same bits (NaN propagates, a tie keeps the new value)."""
        B, N, P, _ = xyz.shape
        for f in range(B):
            for n in range(N):
                for i in range(P):
                    if xyz[f, n, i, 1] != 0.0:
                        return f
            for n in range(N):
                for i in range(P):
                    v = xyz[f, n, i, 2]
                    a, b = zmin[n, i], zmax[n, i]
                    zmin[n, i] = a if (a < v or a != a) else v
                    zmax[n, i] = b if (b > v or b != b) else v
        return B

    @staticmethod
    @njit(cache=True)
    def _sweep(xyz, dirs, pmin, pmax, worst, amplitude):  # pragma: no cover - compiled
        """`update` then `worst()`, `amplitude_m()` for each frame of xyz (B, N, P, 3), all out of
        the plane's shortcut: pmin/pmax (D, N, P) updated in place, worst/amplitude (B, N) out.
        NaN propagates as in np.minimum/np.maximum/np.max and np.argmax takes the first NaN."""
        B, N, P, _ = xyz.shape
        D = dirs.shape[0]
        lo = np.empty((N, P, D))  # the extremes with the directions innermost
        hi = np.empty((N, P, D))
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    lo[n, i, d], hi[n, i, d] = pmin[d, n, i], pmax[d, n, i]
        c, s = dirs[:, 0].copy(), dirs[:, 1].copy()
        spread = np.empty(P)
        for f in range(B):
            for n in range(N):
                for i in range(P):
                    y, z = xyz[f, n, i, 1], xyz[f, n, i, 2]
                    a, b = lo[n, i], hi[n, i]
                    top = -np.inf
                    for d in range(D):
                        v = c[d] * y + s[d] * z
                        m = v if (v < a[d] or v != v) else a[d]
                        x = v if (v > b[d] or v != v) else b[d]
                        a[d], b[d] = m, x
                        sp = x - m
                        if top == top and (sp > top or sp != sp):  # a NaN stays
                            top = sp
                    spread[i] = top
                best, at = spread[0], 0
                for i in range(1, P):
                    if best != best:
                        break
                    if spread[i] > best or spread[i] != spread[i]:
                        best, at = spread[i], i
                worst[f, n], amplitude[f, n] = at, best
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    pmin[d, n, i], pmax[d, n, i] = lo[n, i, d], hi[n, i, d]

    @staticmethod
    @njit(cache=True)
    def _sweep_finite(xyz, dirs, pmin, pmax, worst, amplitude):  # pragma: no cover - compiled
        """`_sweep` when no NaN can arise (finite y, z below 1e300, no NaN in pmin/pmax): plain
        min/max, the directions' loop free of branches (~3x faster)."""
        B, N, P, _ = xyz.shape
        D = dirs.shape[0]
        lo = np.empty((N, P, D))
        hi = np.empty((N, P, D))
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    lo[n, i, d], hi[n, i, d] = pmin[d, n, i], pmax[d, n, i]
        c, s = dirs[:, 0].copy(), dirs[:, 1].copy()
        for f in range(B):
            for n in range(N):
                best, at = -np.inf, 0
                for i in range(P):
                    y, z = xyz[f, n, i, 1], xyz[f, n, i, 2]
                    a, b = lo[n, i], hi[n, i]
                    top = -np.inf  # the spreads are >= +0: the largest is the same as from the first one on
                    for d in range(D):
                        v = c[d] * y + s[d] * z
                        m = min(a[d], v)
                        x = max(b[d], v)
                        a[d] = m
                        b[d] = x
                        top = max(top, x - m)
                    if i == 0 or top > best:
                        best, at = top, i
                worst[f, n], amplitude[f, n] = at, best
        for d in range(D):
            for n in range(N):
                for i in range(P):
                    pmin[d, n, i], pmax[d, n, i] = lo[n, i, d], hi[n, i, d]

    @staticmethod
    @njit(cache=True)
    def _planar(zmin, zmax, sin, worst, amplitude):  # pragma: no cover - compiled
        """`worst()`, `amplitude_m()` in the plane's shortcut, for rows of extremes zmin/zmax (S, N, P)."""
        S, N, P = zmin.shape
        for r in range(S):
            for n in range(N):
                best, at = -np.inf, 0
                for i in range(P):
                    top = -np.inf
                    for d in range(sin.shape[0]):
                        sp = sin[d] * zmax[r, n, i] - sin[d] * zmin[r, n, i]
                        if sp > top or sp != sp:  # a NaN stays
                            top = sp
                    if i == 0 or (best == best and (top > best or top != top)):
                        best, at = top, i
                worst[r, n], amplitude[r, n] = at, best

    class Batch:
        """What `Trails.update_many` saw: per frame of the batch, `moving` (B,), and on request
        `amplitude(rows)` and `strips(rows)`: `amplitude_m()` and `points()` after those frames."""

        def __init__(self, trails, moving, xyz, n0, flat, zprev, worst, amplitude) -> None:
            self.moving = moving
            self._trails, self._xyz, self._n0, self._cap = trails, xyz, n0, trails.capacity
            self._held = min(n0, trails.capacity)
            self._flat, self._zprev, self._sin = flat, zprev, np.ascontiguousarray(trails._dirs[:, 1])
            self._zmin = self._zmax = None
            self._history = None
            self._worst, self._amplitude = worst, amplitude

        def _history_now(self) -> np.ndarray:
            """Frames n0 - held ... n0 + B - 1 (the ring before the batch, then the batch)."""
            if self._history is None:
                ring, n0 = self._trails._ring, self._n0
                self._history = np.concatenate([ring[np.arange(n0 - self._held, n0) % self._cap], self._xyz])
                self._xyz = None
            return self._history

        def _extremes(self) -> tuple[np.ndarray, np.ndarray]:
            """z's extremes after each in-plane frame of the batch, (flat, N, P) each."""
            if self._zmin is None:
                z, (lo, hi) = self._history_z(), self._zprev
                lo = z if lo is None else np.concatenate([lo[None], z])
                hi = z if hi is None else np.concatenate([hi[None], z])
                self._zmin = np.minimum.accumulate(lo, axis=0)[-self._flat :]
                self._zmax = np.maximum.accumulate(hi, axis=0)[-self._flat :]
            return self._zmin, self._zmax

        def _history_z(self) -> np.ndarray:
            xyz = self._xyz if self._xyz is not None else self._history[self._held :]
            return xyz[: self._flat, ..., 2]

        def _rows(self, rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """(rows, worst (S, N), amplitude (S, N)) after each of the frames `rows`."""
            rows = np.asarray(rows, dtype=np.int64)
            n_spans = self._worst.shape[1]
            worst, amplitude = np.zeros((len(rows), n_spans), dtype=np.int64), np.zeros((len(rows), n_spans))
            planar = rows < self._flat
            if planar.any():
                r = rows[planar]
                zmin, zmax = self._extremes()
                w, a = np.zeros((len(r), n_spans), dtype=np.int64), np.zeros((len(r), n_spans))
                Trails._planar(zmin[r], zmax[r], self._sin, w, a)
                worst[planar], amplitude[planar] = w, a
            rest = rows[~planar] - self._flat
            worst[~planar], amplitude[~planar] = self._worst[rest], self._amplitude[rest]
            return rows, worst, amplitude

        def amplitude(self, rows) -> np.ndarray:
            """`amplitude_m()` after each of the frames `rows` (indices into the batch), (S, N)."""
            return self._rows(rows)[2]

        def strips(self, rows, dtype=None) -> list:
            """For each span, `points()` after each of the frames `rows` (ascending indices into the
            batch): an (S, K, 3) array when they all have K points, else a list of (K_s, 3) arrays.
            `dtype`: the points converted to it (np.float32 for a viewer: the history converted once)."""
            rows, worst, _ = self._rows(rows)
            if not len(rows):
                return []
            ends = self._held + 1 + rows  # one past each frame's row in the history
            k = np.minimum(self._n0 + 1 + rows, self._cap)
            h = self._history_now()
            if dtype is not None:
                h = h.astype(dtype, copy=False)
            if (k == k[0]).all():
                t = (ends - k[0])[:, None] + np.arange(k[0])  # (S, K): rows of the history
                flat, (n_spans, n_pts) = h.reshape(-1, 3), h.shape[1:3]  # h[t, j, w] = flat[(t N + j) P + w]
                return [np.take(flat, (t * n_spans + j) * n_pts + worst[:, j, None], axis=0) for j in range(n_spans)]
            return [
                [h[e - m : e, j, w] for e, m, w in zip(ends, k, worst[:, j], strict=True)]
                for j in range(worst.shape[1])
            ]


def wind_arrow(info: RunInfo) -> tuple[np.ndarray, np.ndarray, str] | None:
    """(origin, vector, label) of the wind arrow drawn at the line's start, pointing +y with a
    length of 5 m per m/s (upwind of the line, at the attachment level); None without wind."""
    u = wind_of(info)["wind_speed_m_s"]
    if not u > 0:
        return None
    length = 5.0 * u
    origin = np.array([-20.0, -length - 10.0, 5.0])
    return origin, np.array([0.0, length, 0.0]), f"wind {u:g} m/s"
