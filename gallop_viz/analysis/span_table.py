"""The per-span galloping lines of the summary and the table file of every span (`GallopingSink.lines`)."""

from __future__ import annotations

import csv
from dataclasses import dataclass, fields
from pathlib import Path

#: Motion below this peak-to-peak amplitude [m] counts as none (no loops, no onset; `galloping`).
TINY_M = 1e-6
#: The motion grows (or decays) when the final window's amplitude is this many times the early one's.
GROWTH_RATIO = 2.0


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
    #: The conductor's name on a line of several ("" for one).
    conductor: str = ""

    @property
    def trend(self) -> str:
        if self.final_m < TINY_M:
            return "none"
        if self.final_m > GROWTH_RATIO * self.early_m:
            return "grows"
        if self.final_m * GROWTH_RATIO < self.early_m:
            return "decays"
        return "steady"


def span_text(r: SpanGalloping) -> str:
    """One span's galloping summary line (without its label)."""
    name = f"{r.conductor} span {r.span}" if r.conductor else f"span {r.span}"
    txt = f"{name}: {r.total_m:.3f} m peak-to-peak at {r.total_at_m:.1f} m"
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
    return txt


def write_span_table(results: list[SpanGalloping], path: str | Path) -> None:
    """Every span's galloping numbers as CSV, one row a span (amplitudes [m], positions [m], onset [s])."""
    names = [f.name for f in fields(SpanGalloping)] + ["trend"]
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(names)
        for r in results:
            out.writerow([getattr(r, n) if getattr(r, n) is not None else "" for n in names])
