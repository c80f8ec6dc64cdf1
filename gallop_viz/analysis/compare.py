"""Compare two runs' tension histories and cable shapes (the logic behind `gallop compare`).

A run is a `Series` (from frames in memory, or read from an MCAP recording or an .rrd file by
`gallop_viz.cli.compare.load_series`). `compare(a, b)`
aligns them in time over their common interval - directly when both have the same output times,
otherwise by linear interpolation of B onto A's times - and measures:

    max |T_B - T_A| [N] (and at what time), relative to A's peak tension;
    RMS of T_B - T_A [N]; both peak tensions; the largest distance |r_B - r_A| [m] between the
    cable points of the same material coordinate s at A's geometry times (B interpolated in
    time, and along s when the grids differ); with the twist ([torsion] runs, `Series.twist`) each twist
    column as the tension: max |diff| [deg] relative to A's largest |twist|, RMS, both largest |twist|.

`failures(c, ...)` lists the tolerances exceeded; an empty list means the runs agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver import Frame
from solver.errors import InputError


@dataclass
class Series:
    """One run's tension history and (possibly decimated) cable geometry, SI units."""

    name: str
    t: np.ndarray  # (n,) [s]
    tension: np.ndarray  # (n,) [N]
    geo_t: np.ndarray  # (k,) [s]
    cable: np.ndarray | None  # (k, N, M + 1, 3) [m]; None when the source has no geometry
    note: str = ""  # e.g. "truncated"
    #: (n, 2) the twist [deg] at the times t (TWIST_COLUMNS: `FrameBatch.twist_deg`); None: a run without [torsion]
    twist: np.ndarray | None = None

    @staticmethod
    def from_frames(name: str, frames: list[Frame], geometry_every: int = 1) -> Series:
        geo = frames[::geometry_every]
        twist = np.stack([f.twist_deg for f in frames]) if frames and frames[0].twist_deg is not None else None
        return Series(
            name,
            np.array([f.t_s for f in frames]),
            np.array([f.tension_N for f in frames]),
            np.array([f.t_s for f in geo]),
            np.stack([f.cable_xyz for f in geo]),
            twist=twist,
        )


#: The twist's columns of `Series.twist`, in order (the CSV's and the recording's names).
TWIST_COLUMNS = ("twist_max_deg", "twist_mid_deg")


@dataclass
class TwistDiff:
    """One twist column of two runs compared as the tension is: B - A on the common times [deg]."""

    column: str
    max_abs_deg: float
    t_max_abs: float
    max_rel: float  # relative to A's largest |twist| of the column
    rms_deg: float
    peak_a: tuple[float, float]  # (largest |twist| [deg], t)
    peak_b: tuple[float, float]


@dataclass
class Comparison:
    a: Series
    b: Series
    t0: float
    t1: float
    aligned: str  # "same output times" | "B interpolated onto A's times"
    t: np.ndarray  # common times [s]
    diff: np.ndarray  # T_B - T_A on them [N]
    max_abs_N: float
    t_max_abs: float
    max_rel: float
    rms_N: float
    peak_a: tuple[float, float]  # (N, t)
    peak_b: tuple[float, float]
    disp_m: float  # nan when not available
    t_disp: float
    disp_note: str
    coverage_gap_s: float  # how much of the longer run lies outside the overlap [s]
    twist: tuple[TwistDiff, ...] = ()  # both runs with twist: each column compared
    twist_note: str = ""  # one run only with twist: which


def _peak(t: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    k = int(np.argmax(T))
    return float(T[k]), float(t[k])


def _resample_s(cable: np.ndarray, m_points: int) -> np.ndarray:
    """Cable points (..., M + 1, 3) re-sampled to m_points along the uniform material grid s."""
    src = np.linspace(0.0, 1.0, cable.shape[-2])
    dst = np.linspace(0.0, 1.0, m_points)
    flat = np.moveaxis(cable, -2, -1).reshape(-1, cable.shape[-2])
    out = np.stack([np.interp(dst, src, row) for row in flat])
    return np.moveaxis(out.reshape(*cable.shape[:-2], 3, m_points), -1, -2)


def _displacement(a: Series, b: Series, t0: float, t1: float, tol_t: float) -> tuple[float, float, str]:
    if a.cable is None or b.cable is None:
        return math.nan, math.nan, "no geometry in " + (a.name if a.cable is None else b.name)
    if a.cable.shape[1] != b.cable.shape[1]:
        raise InputError(f"cannot compare {a.name} ({a.cable.shape[1]} spans) with {b.name} ({b.cable.shape[1]} spans)")
    bc = b.cable if b.cable.shape[2] == a.cable.shape[2] else _resample_s(b.cable, a.cable.shape[2])
    note = "" if b.cable.shape[2] == a.cable.shape[2] else f"B re-sampled along s to {a.cable.shape[2]} points"
    inside = (a.geo_t >= t0 - tol_t) & (a.geo_t <= t1 + tol_t)
    best, t_best = 0.0, math.nan
    for ta, ca in zip(a.geo_t[inside], a.cable[inside], strict=True):
        j = int(np.searchsorted(b.geo_t, ta - tol_t))
        if j < len(b.geo_t) and abs(b.geo_t[j] - ta) <= tol_t:
            cb = bc[j]
        elif 0 < j < len(b.geo_t):
            w = (ta - b.geo_t[j - 1]) / (b.geo_t[j] - b.geo_t[j - 1])
            cb = (1 - w) * bc[j - 1] + w * bc[j]
        else:
            continue
        d = float(np.sqrt(((cb - ca) ** 2).sum(axis=-1)).max())
        if d > best or math.isnan(t_best):
            best, t_best = d, float(ta)
    if math.isnan(t_best):
        return math.nan, math.nan, "no common geometry times"
    return best, t_best, note


def compare(a: Series, b: Series) -> Comparison:
    """Align B to A in time and measure the differences (see the module docstring)."""
    for s in (a, b):
        if len(s.t) == 0:
            raise InputError(f"{s.name}: holds no frames to compare")
    t0, t1 = max(a.t[0], b.t[0]), min(a.t[-1], b.t[-1])
    dt = min(np.diff(a.t).min() if len(a.t) > 1 else 1.0, np.diff(b.t).min() if len(b.t) > 1 else 1.0)
    tol_t = 1e-6 * dt
    if t1 < t0 - tol_t:
        raise InputError(f"{a.name} ({a.t[0]:.4g}..{a.t[-1]:.4g} s) and {b.name} do not overlap in time")
    same = len(a.t) == len(b.t) and np.allclose(a.t, b.t, rtol=0.0, atol=tol_t)
    keep = np.ones(len(a.t), dtype=bool) if same else (a.t >= t0 - tol_t) & (a.t <= t1 + tol_t)
    t = a.t[keep]

    def on_a(series_b: np.ndarray) -> np.ndarray:
        """B's values at the common times (A's)."""
        return series_b if same else np.interp(t, b.t, series_b)

    ta, tb = a.tension[keep], on_a(b.tension)
    aligned = "same output times" if same else "B interpolated linearly onto A's times"
    diff = tb - ta
    k = int(np.argmax(np.abs(diff)))
    peak_a, peak_b = _peak(a.t, a.tension), _peak(b.t, b.tension)
    max_abs = float(abs(diff[k]))
    disp, t_disp, note = _displacement(a, b, t0, t1, tol_t)
    gap = max(a.t[-1], b.t[-1]) - t1 + t0 - min(a.t[0], b.t[0])
    # runs with different time steps end within one output interval of each other
    gap_tol = max(float(np.median(np.diff(s.t))) if len(s.t) > 1 else 0.0 for s in (a, b)) + tol_t
    return Comparison(
        a=a,
        b=b,
        t0=float(t0),
        t1=float(t1),
        aligned=aligned,
        t=t,
        diff=diff,
        max_abs_N=max_abs,
        t_max_abs=float(t[k]),
        max_rel=max_abs / abs(peak_a[0]) if peak_a[0] else math.inf,
        rms_N=float(np.sqrt(np.mean(diff**2))),
        peak_a=peak_a,
        peak_b=peak_b,
        disp_m=disp,
        t_disp=t_disp,
        disp_note=note,
        coverage_gap_s=float(gap if gap > gap_tol else 0.0),
        twist=_twist_diffs(a, b, t, keep, on_a),
        twist_note=""
        if (a.twist is None) == (b.twist is None)
        else f"twist recorded in {'A' if b.twist is None else 'B'} only",
    )


def _twist_diffs(a: Series, b: Series, t: np.ndarray, keep: np.ndarray, on_a) -> tuple[TwistDiff, ...]:
    """Each twist column of A and B compared on the common times `t` (A's rows `keep`; B's values by `on_a`)."""
    if a.twist is None or b.twist is None:
        return ()
    out = []
    for j, column in enumerate(TWIST_COLUMNS):
        diff = on_a(b.twist[:, j]) - a.twist[keep, j]
        k = int(np.argmax(np.abs(diff)))
        peak_a, peak_b = _peak(a.t, np.abs(a.twist[:, j])), _peak(b.t, np.abs(b.twist[:, j]))
        max_abs = float(abs(diff[k]))
        rel = max_abs / peak_a[0] if peak_a[0] else (0.0 if max_abs == 0.0 else math.inf)
        out.append(TwistDiff(column, max_abs, float(t[k]), rel, float(np.sqrt(np.mean(diff**2))), peak_a, peak_b))
    return tuple(out)


def failures(
    c: Comparison,
    tol_rel: float | None = 1e-6,
    tol_abs_N: float | None = None,
    tol_disp_m: float | None = None,
    allow_partial: bool = False,
) -> list[str]:
    """The tolerances a comparison exceeds, one sentence each (empty: within tolerance)."""
    out = []
    if tol_rel is not None and not c.max_rel <= tol_rel:
        out.append(
            f"tension differs by {c.max_abs_N:.6g} N at t = {c.t_max_abs:.4g} s = {c.max_rel:.3g} of the peak "
            f"{c.peak_a[0]:.6g} N (tolerance {tol_rel:g})"
        )
    if tol_abs_N is not None and not c.max_abs_N <= tol_abs_N:
        out.append(f"tension differs by {c.max_abs_N:.6g} N at t = {c.t_max_abs:.4g} s (tolerance {tol_abs_N:g} N)")
    if tol_disp_m is not None and not c.disp_m <= tol_disp_m:
        what = f"{c.disp_m:.6g} m at t = {c.t_disp:.4g} s" if not math.isnan(c.disp_m) else c.disp_note
        out.append(f"cable positions differ by {what} (tolerance {tol_disp_m:g} m)")
    for d in c.twist:
        if tol_rel is not None and not d.max_rel <= tol_rel:
            out.append(
                f"{d.column} differs by {d.max_abs_deg:.6g} deg at t = {d.t_max_abs:.4g} s = {d.max_rel:.3g} of A's "
                f"largest |twist| {d.peak_a[0]:.6g} deg (tolerance {tol_rel:g})"
            )
    if c.twist_note:
        out.append(f"{c.twist_note}: the runs do not both have [torsion]")
    if c.coverage_gap_s > 0 and not allow_partial:
        out.append(
            f"time ranges differ: {c.a.name} {c.a.t[0]:.4g}..{c.a.t[-1]:.4g} s, {c.b.name} "
            f"{c.b.t[0]:.4g}..{c.b.t[-1]:.4g} s (compared over {c.t0:.4g}..{c.t1:.4g} s; --allow-partial accepts it)"
        )
    return out


def report_lines(c: Comparison) -> list[str]:
    def name(s: Series) -> str:
        return s.name + (f" ({s.note})" if s.note else "")

    disp = f"{c.disp_m:.6g} m at t = {c.t_disp:.4g} s" if not math.isnan(c.disp_m) else "n/a"
    if c.disp_note:
        disp += f" ({c.disp_note})"
    return [
        f"A            {name(c.a)}: {len(c.a.t)} frames, t = {c.a.t[0]:.4g}..{c.a.t[-1]:.4g} s",
        f"B            {name(c.b)}: {len(c.b.t)} frames, t = {c.b.t[0]:.4g}..{c.b.t[-1]:.4g} s",
        f"aligned      {c.aligned}, {len(c.t)} times over {c.t0:.4g}..{c.t1:.4g} s",
        f"peak tension A {c.peak_a[0]:.6g} N at t = {c.peak_a[1]:.4g} s, "
        f"B {c.peak_b[0]:.6g} N at t = {c.peak_b[1]:.4g} s",
        f"tension diff max {c.max_abs_N:.6g} N at t = {c.t_max_abs:.4g} s ({c.max_rel:.3g} of A's peak), "
        f"RMS {c.rms_N:.6g} N",
        f"displacement max difference {disp}",
        *(
            f"{d.column} largest |twist| A {d.peak_a[0]:.6g} deg at t = {d.peak_a[1]:.4g} s, B {d.peak_b[0]:.6g} "
            f"deg at t = {d.peak_b[1]:.4g} s; diff max {d.max_abs_deg:.6g} deg at t = {d.t_max_abs:.4g} s "
            f"({d.max_rel:.3g} of A's largest), RMS {d.rms_deg:.6g} deg"
            for d in c.twist
        ),
        *([f"twist        {c.twist_note}"] if c.twist_note else []),
    ]


def plot(c: Comparison, path: str | Path) -> None:
    """PNG: both tension histories above, their difference B - A below; with the twist in both runs a third panel of
    both mid-span twists [deg]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    twist = bool(c.twist)
    fig, axes = plt.subplots(2 + twist, 1, figsize=(10, 6.5 + 2.5 * twist), sharex=True,
                             height_ratios=[3, 2, 2][: 2 + twist])  # fmt: skip
    top, bottom = axes[0], axes[1]
    top.plot(c.a.t, c.a.tension, label=f"A: {Path(c.a.name).name}", lw=1.4)
    top.plot(c.b.t, c.b.tension, label=f"B: {Path(c.b.name).name}", lw=1.0, ls="--")
    top.set_ylabel("horizontal tension [N]")
    top.legend(loc="best")
    top.grid(alpha=0.3)
    bottom.plot(c.t, c.diff, color="tab:red", lw=1.0)
    bottom.set_ylabel("T_B - T_A [N]")
    bottom.set_xlabel("simulated time [s]")
    bottom.set_title(f"max |diff| {c.max_abs_N:.4g} N ({c.max_rel:.3g} of A's peak), RMS {c.rms_N:.4g} N", fontsize=9)
    bottom.grid(alpha=0.3)
    if twist:
        mid = c.twist[1]
        axes[1].set_xlabel("")
        axes[2].plot(c.a.t, c.a.twist[:, 1], label="A", lw=1.4)
        axes[2].plot(c.b.t, c.b.twist[:, 1], label="B", lw=1.0, ls="--")
        axes[2].set_ylabel("twist at mid-span 1 [deg]")
        axes[2].set_xlabel("simulated time [s]")
        axes[2].set_title(f"max |diff| {mid.max_abs_deg:.4g} deg ({mid.max_rel:.3g} of A's largest)", fontsize=9)
        axes[2].legend(loc="best")
        axes[2].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
