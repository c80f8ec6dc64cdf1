"""The conductor's twist over a run (issue 21, docs/torsion.md): `TwistHistory` folds batches into the largest
|twist| of any point and when (`FrameBatch.twist_max_deg`), and keeps the mid-span twist of span 1
(`FrameBatch.twist_mid_deg`) to find its dominant frequency (FFT); the summary's `twist` line. `twist_marker` is
the segment the viewers draw across the conductor at mid-span of span 1, turned by the twist.

Signs (docs/torsion.md section 1.1): the twist is positive nose-up, the windward side (-y) rising: a point at
(y, z) relative to the axis moves to (y cos theta + z sin theta, -y sin theta + z cos theta).
"""

from __future__ import annotations

import math

import numpy as np

from solver.run.batch import FrameBatch

#: The length of the twist marker the viewers draw across the conductor [m] (before the drawing's exaggeration).
TWIST_MARKER_M = 2.0


def twist_marker(centre: np.ndarray, twist_deg: np.ndarray, length_m: float = TWIST_MARKER_M) -> np.ndarray:
    """(K, 2, 3) segments of `length_m` centred on `centre` (K, 3), lying across the line (along y) at zero twist and
    turned by `twist_deg` (K,) nose-up in the y-z plane: the first end is the windward one (-y), which rises."""
    c = np.asarray(centre, dtype=float).reshape(-1, 3)
    th = np.radians(np.asarray(twist_deg, dtype=float).reshape(-1))
    h = 0.5 * length_m
    half = np.zeros((len(th), 3))
    half[:, 1], half[:, 2] = -h * np.cos(th), h * np.sin(th)  # the windward end (-h, 0) turned by theta
    return np.stack([c + half, c - half], axis=1)


def mid_span_point(cable_xyz: np.ndarray, row: int = 0) -> np.ndarray:
    """(K, 3) the point at mid-span (s = 1/2) of row `row` of cables (K, R, P, 3): the middle point, or the mean of
    the two middle ones when P is even."""
    p = cable_xyz.shape[-2]
    pts = cable_xyz[:, row]
    return pts[:, p // 2] if p % 2 else 0.5 * (pts[:, p // 2 - 1] + pts[:, p // 2])


def dominant_frequency(t_s: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """(the frequency [Hz] of the largest peak of |FFT| of `values` at times `t_s` less their mean, the FFT's bin
    width [Hz]): sampled onto a uniform grid of the median step when the times are not uniform; the peak's place
    refined by a parabola through the log-magnitudes of its bin and its neighbours. nan for fewer than 4 samples or
    a constant signal."""
    t, v = np.asarray(t_s, dtype=float), np.asarray(values, dtype=float)
    ok = np.isfinite(t) & np.isfinite(v)
    t, v = t[ok], v[ok]
    if len(t) < 4 or not t[-1] > t[0]:
        return math.nan, math.nan
    dt = float(np.median(np.diff(t)))
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0.0):
        n = int(round((t[-1] - t[0]) / dt)) + 1
        grid = t[0] + dt * np.arange(n)
        v, t = np.interp(grid, t, v), grid
    v = v - v.mean()
    spectrum = np.abs(np.fft.rfft(v))
    df = 1.0 / (len(v) * dt)
    if len(spectrum) < 3 or not spectrum[1:].max() > 1e-12 * max(np.abs(v).max(), 1e-300) * len(v):
        return math.nan, df
    k = 1 + int(np.argmax(spectrum[1:]))
    shift = 0.0
    if k + 1 < len(spectrum):
        a, b, c = np.log(np.maximum(spectrum[k - 1 : k + 2], 1e-300))
        denom = a - 2.0 * b + c
        shift = 0.5 * (a - c) / denom if denom < 0.0 else 0.0
    return (k + float(np.clip(shift, -0.5, 0.5))) * df, df


class TwistHistory:
    """The largest |twist| of any point over a run (`twist_max_deg`) and when; the mid-span twist's history."""

    def __init__(self) -> None:
        self.peak_deg, self.t_peak_s = -math.inf, math.nan
        self.mid_peak_deg, self.t_mid_peak_s = -math.inf, math.nan
        self._t: list[np.ndarray] = []
        self._mid: list[np.ndarray] = []

    def add(self, batch: FrameBatch) -> None:
        if batch.twist_deg is None or not len(batch):
            return
        top, mid = np.abs(batch.twist_max_deg), batch.twist_mid_deg
        i, j = int(np.argmax(top)), int(np.argmax(np.abs(mid)))
        if top[i] > self.peak_deg:
            self.peak_deg, self.t_peak_s = float(top[i]), float(batch.t_s[i])
        if abs(mid[j]) > self.mid_peak_deg:
            self.mid_peak_deg, self.t_mid_peak_s = float(abs(mid[j])), float(batch.t_s[j])
        self._t.append(np.array(batch.t_s, dtype=float))
        self._mid.append(np.array(mid, dtype=float))

    @property
    def seen(self) -> bool:
        return bool(self._t)

    def mid_series(self) -> tuple[np.ndarray, np.ndarray]:
        """(t [s], twist at mid-span of span 1 [deg]) of every frame seen."""
        if not self._t:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(self._t), np.concatenate(self._mid)

    def lines(self) -> list[str]:
        """The summary's `twist` line (none for a run without twist)."""
        if not self.seen:
            return []
        t, mid = self.mid_series()
        f, df = dominant_frequency(t, mid)
        freq = "no oscillation" if math.isnan(f) else f"dominant frequency {f:.4g} Hz (FFT bin {df:.3g} Hz)"
        return [
            f"twist        largest {self.peak_deg:.3f} deg at t = {self.t_peak_s:.3f} s (any point); mid-span of span "
            f"1: largest {self.mid_peak_deg:.3f} deg at t = {self.t_mid_peak_s:.3f} s, {freq}"
        ]
