"""The size of a run before it starts: estimated steps, memory and compute time of `gallop run`.

A run of more than LARGE_CELLS cells is estimated before its arrays are made: its steps from small
copies of the scenario (the same line at SMALL_CELLS and twice as many cells a span: a CFL-chosen step
shrinks as the cells grow, dt ~ 1/N to 0.02 %; an explicit one does not), its memory from the bytes a cell
costs (the scheme's arrays, one batch of frames and the summary's buffer of frames, BYTES_PER_CELL; the
galloping measures' history of up to HISTORY_MAX frames of every point; the modal scheme's basis grows
as the square of the cells), its time from a conservative rate of cell-steps a second. A run
estimated beyond NOTE_S seconds or NOTE_BYTES is announced on stderr; one needing more memory than
the machine has (os.sysconf) is refused with one line (InputError, exit 2).
"""

from __future__ import annotations

import math
import os
import sys

from gallop_viz.analysis.galloping import HISTORY_MAX
from solver.errors import InputError

#: Runs of fewer cells (over all spans) are not estimated (their start stays as fast as it was).
LARGE_CELLS = 100_000
#: Cells a span of the small copy that gives the step count.
SMALL_CELLS = 64
#: Bytes a cell costs: the scheme's arrays (<= ~170 measured with tracemalloc for ader5), a frame's
#: points (3 doubles) in one batch and in the summary's 64-frame buffer, rounded up.
BYTES_PER_CELL = 2048
#: Bytes a frame's point costs in the galloping measures' history (y, z as float32), of at most
#: HISTORY_MAX + 1 frames (gallop_viz.analysis.galloping).
HISTORY_BYTES = 8
#: Cell-steps a second, conservative (bench floors: upwind 7.7e8, ader3 1.1e8-2.5e8 cell-steps/s).
RATE = {"upwind": 4e8}
DEFAULT_RATE = 5e7
#: Announce a run estimated to need more than this.
NOTE_S = 60.0
NOTE_BYTES = 1 << 30


def machine_memory() -> int | None:
    """Physical memory of the machine [bytes], or None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def estimate(scenario) -> tuple[int, int, float, float]:
    """(cells over all spans, steps, bytes, seconds) of a run of `scenario`, before it is built."""
    from solver import simulate

    n = scenario.numerics.cells_per_span
    spans = scenario.n_spans_total
    cells = n * spans
    small = min(n, SMALL_CELLS)
    a = simulate(scenario.with_overrides(cells_per_span=small))
    b = simulate(scenario.with_overrides(cells_per_span=small * 2)).dt_s if small * 2 <= n else a.dt_s
    dt_s = b if a.dt_s == b else b * 2 * small / n  # an explicit step: the same at any grid; else dt ~ ds
    first = getattr(a, "sims", [a])[0]  # a line of several sections: its first section's end time
    steps = max(1, math.ceil(first.statics.seconds(first.t_end_star) / dt_s - 1e-9))
    if scenario.output.every_steps is not None:
        frames = -(-steps // scenario.output.every_steps) + 1
    else:  # every so many seconds: as many frames at any grid
        frames = -(-a.n_steps // a.every_steps) + 1
    points = spans * (n + 1)
    memory = cells * BYTES_PER_CELL + points * HISTORY_BYTES * min(HISTORY_MAX + 1, frames)
    if scenario.numerics.scheme == "modal":
        memory += spans * n * n * 16
    seconds = cells * steps / RATE.get(scenario.numerics.scheme, DEFAULT_RATE)
    return cells, steps, memory, seconds


def size_text(x: float) -> str:
    return f"{x / 1e9:.3g} GB" if x >= 1e9 else f"{x / 1e6:.3g} MB"


def duration_text(s: float) -> str:
    return f"{s / 3600:.3g} h" if s >= 3600 else f"{s / 60:.3g} min" if s >= 60 else f"{s:.3g} s"


def check_run_size(scenario, memory_bytes: int | None = None) -> None:
    """Say so on stderr before a long or large run; InputError for one beyond the machine's memory."""
    if scenario.numerics.cells_per_span * scenario.n_spans_total <= LARGE_CELLS:
        return
    cells, steps, memory, seconds = estimate(scenario)
    have = machine_memory() if memory_bytes is None else memory_bytes
    what = f"{cells:,} cells x {steps:,} steps: about {size_text(memory)} of memory"
    what += f" and {duration_text(seconds)} of compute"
    if have is not None and memory > have:
        raise InputError(f"{what}, beyond this machine's {size_text(have)}; use fewer --cells-per-span")
    if seconds > NOTE_S or memory > NOTE_BYTES:
        sys.stderr.write(f"gallop: note: a large run, {what} (an estimate; Ctrl-C stops it, keeping its files)\n")
